"""Several seeded trainings of one model: the mean and spread of their errors, and their ensemble."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visrssi.models.evaluate import euclidean_errors


@dataclass(frozen=True)
class SeedRun:
    """One seed's val and test estimates (the same windows for every seed of a model)."""

    seed: int
    val: np.ndarray
    test: np.ndarray


def spread(values: list[float]) -> float:
    """The sample standard deviation across seeds (0 for a single seed)."""
    return float(np.std(values, ddof=1)) if len(values) > 1 else 0.0


def mean_errors(estimates: list[np.ndarray], truth: np.ndarray) -> list[float]:
    return [round(float(euclidean_errors(e, truth).mean()), 4) for e in estimates]


def summary(val_truth: np.ndarray, test_truth: np.ndarray, estimates: dict[str, list[np.ndarray]],
            seeds: list[int]) -> dict:
    """Per seed and in mean and spread, the val and test mean error of each kind of estimate
    (`estimates`: {"val": [...], "test": [...]} per seed, in `seeds` order)."""
    val, test = mean_errors(estimates["val"], val_truth), mean_errors(estimates["test"], test_truth)
    return {"seeds": seeds, "val_mean_m": val, "test_mean_m": test,
            "val": {"mean_m": round(float(np.mean(val)), 4), "spread_m": round(spread(val), 4)},
            "test": {"mean_m": round(float(np.mean(test)), 4), "spread_m": round(spread(test), 4)}}


def ensemble(runs: list[SeedRun]) -> tuple[np.ndarray, np.ndarray]:
    """The seeds' averaged val and test estimates."""
    return np.mean([r.val for r in runs], axis=0), np.mean([r.test for r in runs], axis=0)
