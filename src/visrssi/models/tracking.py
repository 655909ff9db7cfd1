"""Map-aware tracking: a causal particle filter over a model's per-window position estimates.

The motion model is what the site and the platform allow: each particle moves by a random walk
(`motion_sd_m_per_sqrt_s` times the square root of the time step), never faster than the
platform's top speed (`align.max_speed_m_s`), and a move that would cross one of site.json's walls
is refused (the particle stays where it was). Each estimate weights the particles by a Gaussian of
sd `measurement_sd_m` (the model's own val error, per axis); the filtered position is the weighted
mean, and the particles are resampled systematically after every estimate. It reads only the
present and the past, so the live locator runs the same `Tracker`.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from visrssi.models.settings import TrackSettings


def wall_segments(walls: Sequence[Sequence[Sequence[float]]]) -> np.ndarray:
    """(segments, 2 ends, 2) from site.json's wall polylines."""
    pieces = [[wall[i], wall[i + 1]] for wall in walls for i in range(len(wall) - 1)]
    return np.asarray(pieces, np.float64).reshape(-1, 2, 2)


def crosses_wall(start: np.ndarray, end: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Which moves start[i] -> end[i] cross (or touch) any wall segment."""
    if not len(segments):
        return np.zeros(len(start), bool)
    a, b = segments[None, :, 0], segments[None, :, 1]
    p, q = start[:, None], end[:, None]

    def side(o, u, v):  # sign of the cross product (u - o) x (v - o)
        du, dv = u - o, v - o
        return np.sign(du[..., 0] * dv[..., 1] - du[..., 1] * dv[..., 0])

    hits = (side(p, q, a) * side(p, q, b) <= 0) & (side(a, b, p) * side(a, b, q) <= 0)
    moved = np.any(start != end, axis=1)
    return hits.any(axis=1) & moved


class Tracker:
    """One target's particle filter; `update` takes each new estimate in time order."""

    def __init__(self, settings: TrackSettings, walls: np.ndarray, measurement_sd_m: np.ndarray, seed: int):
        self.settings = settings
        self.walls = walls
        self.sd = np.maximum(np.asarray(measurement_sd_m, np.float64), 1e-3)
        self.rng = np.random.default_rng(seed)
        self.particles: np.ndarray | None = None
        self.t_ns: int | None = None

    def update(self, t_ns: int, estimate: Sequence[float]) -> np.ndarray:
        estimate = np.asarray(estimate, np.float64)
        n = self.settings.particles
        if self.particles is None or t_ns <= self.t_ns:
            self.particles = estimate + self.sd * self.rng.standard_normal((n, 2))
        else:
            dt = (t_ns - self.t_ns) / 1e9
            step = self.settings.motion_sd_m_per_sqrt_s * np.sqrt(dt) * self.rng.standard_normal((n, 2))
            reach = self.settings.max_speed_m_s * dt
            length = np.linalg.norm(step, axis=1, keepdims=True)
            step *= np.minimum(1.0, reach / np.maximum(length, 1e-12))
            moved = self.particles + step
            blocked = crosses_wall(self.particles, moved, self.walls)
            moved[blocked] = self.particles[blocked]
            self.particles = moved
        self.t_ns = t_ns
        log_w = -0.5 * (((estimate - self.particles) / self.sd) ** 2).sum(axis=1)
        w = np.exp(log_w - log_w.max())
        w /= w.sum()
        filtered = w @ self.particles
        cumulative = np.cumsum(w)
        cumulative[-1] = 1.0
        self.particles = self.particles[np.searchsorted(cumulative, (self.rng.random() + np.arange(n)) / n)]
        return filtered


def measurement_sd(predicted: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Per-axis RMS error of a model's estimates (on val): the filter's measurement sd."""
    return np.sqrt(np.mean((np.asarray(predicted, np.float64) - truth) ** 2, axis=0))


def track(keys: pd.DataFrame, predicted: np.ndarray, settings: TrackSettings, walls: np.ndarray,
          sd: np.ndarray) -> np.ndarray:
    """Filter the estimates of every (session, beacon) in time order; rows keep their order."""
    out = np.empty((len(keys), 2), np.float64)
    frame = keys.reset_index(drop=True)
    for number, (_, rows) in enumerate(frame.groupby(["session", "beacon"], sort=True)):
        tracker = Tracker(settings, walls, sd, seed=settings.seed + number)
        for i in rows.sort_values("t", kind="stable").index:
            out[i] = tracker.update(int(frame.at[i, "t"]), predicted[i])
    return out
