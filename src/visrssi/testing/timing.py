"""Timing that another process's load disturbs least: the works take turns, the fastest run counts.

The 2 cores here are often shared, and a burst of load that lands on one side of a ratio only
skews it; taking turns within each round spreads such bursts over all works alike.
"""

from __future__ import annotations

import time


def fastest(repeats: int, **works) -> dict[str, tuple[object, float]]:
    """Per work: (result, fastest wall time in seconds) over `repeats` rounds of taking turns."""
    best: dict[str, tuple[object, float]] = {}
    for _ in range(repeats):
        for name, work in works.items():
            started = time.perf_counter()
            result = work()
            elapsed = time.perf_counter() - started
            if name not in best or elapsed < best[name][1]:
                best[name] = (result, elapsed)
    return best


def fastest_per_call(seconds: float, rounds: int = 5, **steps) -> dict[str, float]:
    """Per step function: its fastest seconds per call, each round calling it for about
    seconds / rounds (the call count comes from one timed warm-up call)."""
    calls = {}
    for name, step in steps.items():
        started = time.perf_counter()
        step()  # warm-up, and the time of one call
        calls[name] = max(1, round(seconds / rounds / (time.perf_counter() - started)))

    def repeated(step, count):
        return lambda: [step() for _ in range(count)]

    timings = fastest(rounds, **{name: repeated(step, calls[name]) for name, step in steps.items()})
    return {name: elapsed / calls[name] for name, (_, elapsed) in timings.items()}
