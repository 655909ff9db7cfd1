"""Slow random processes shared by the radio model (RSSI drift) and the camera (exposure drift)."""

from __future__ import annotations

import numpy as np


def ornstein_uhlenbeck(rng: np.random.Generator, times_s: np.ndarray, sigma: float, tau_s: float,
                       dims: int = 1) -> np.ndarray:
    """A stationary OU process (std `sigma`, correlation time `tau_s`) at increasing times: [N, dims]."""
    out = np.empty((len(times_s), dims))
    if len(times_s) == 0:
        return out
    out[0] = rng.normal(0.0, sigma, dims)
    keep = np.exp(-np.diff(times_s) / tau_s)
    shocks = rng.standard_normal((len(keep), dims)) * (sigma * np.sqrt(1.0 - keep**2))[:, None]
    for i in range(len(keep)):  # one step per sample time (frames, seconds), never per reading
        out[i + 1] = keep[i] * out[i] + shocks[i]
    return out
