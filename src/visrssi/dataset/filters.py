"""Filter each (gateway, beacon) RSSI series of a session before windowing.

    apply_filter(readings, settings) -> readings with `rssi` filtered

Every method steps by the real time between readings and starts afresh after a gap longer than
`interpolate.max_gap_s`; `filter.causal: false` picks a method's offline variant. The methods,
their libraries and what each does at a segment's start are in docs/filters.md.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import numpy as np
import pandas as pd
from filterpy.kalman import KalmanFilter
from scipy import signal

from visrssi.dataset.io import write_table
from visrssi.dataset.settings import METHODS, CAUSAL_ONLY, KalmanParams, MovingAverageParams, FourierParams, ParticleParams, GreyParams, FilterSettings

log = logging.getLogger(__name__)

SERIES = ["gateway", "beacon"]

# What each method does at a segment's start (after a gap or at the first reading).
METHOD_DOCS = {
    "none": "readings pass unchanged",
    "kalman": "the level restarts at the first reading, with the measurement variance",
    "moving_average": "the window holds only the segment's readings, so it starts with one",
    "fourier": "the filter starts in its steady state at the first reading (no ramp from 0)",
    "particle": "the particles are drawn afresh around the first reading, which passes unchanged",
    "grey": "the first two readings pass unchanged; the model needs three",
}


class FilterError(ValueError):
    """The filter settings cannot be used; the message names the key."""


def segments(t_ns: np.ndarray, max_gap_s: float) -> np.ndarray:
    """Segment number of each reading of one time-sorted series: a new one after each gap."""
    return np.concatenate([[0], np.cumsum(np.diff(t_ns) > max_gap_s * 1e9)]).astype(np.int64)


def kalman(t: np.ndarray, z: np.ndarray, params: KalmanParams, causal: bool) -> np.ndarray:
    """A random-walk level: variance grows by `process_var_db2_per_s` per second between readings."""
    r = params.measurement_var_db2
    dt = np.diff(t, prepend=t[0])
    kf = KalmanFilter(dim_x=1, dim_z=1)
    # A diffuse prior at the first reading: after its update the level is z0 with variance ~ R.
    kf.x, kf.P, kf.F, kf.H, kf.R = np.array([[z[0]]]), np.array([[1e9 * r]]), np.eye(1), np.eye(1), np.array([[r]])
    qs = (params.process_var_db2_per_s * dt).reshape(-1, 1, 1)
    fs = np.ones((len(z), 1, 1))
    means, covs, _, _ = kf.batch_filter(z.reshape(-1, 1, 1), Fs=fs, Qs=qs, update_first=False)
    if causal:
        return means[:, 0, 0]
    smoothed, _, _, _ = kf.rts_smoother(means, covs, Fs=fs, Qs=qs)
    return smoothed[:, 0, 0]


def moving_average(t: np.ndarray, z: np.ndarray, params: MovingAverageParams, causal: bool) -> np.ndarray:
    """Mean of the readings in the last `window_s` (causal) or in `window_s` centred on the reading."""
    index = pd.to_datetime(np.round(t * 1e9).astype(np.int64))
    series = pd.Series(z, index=index)
    window = pd.Timedelta(seconds=params.window_s)
    if causal:
        return series.rolling(window, closed="right").mean().to_numpy()
    return series.rolling(window, center=True, closed="both").mean().to_numpy()


def _grid_steps(t: np.ndarray, grid_hz: float) -> np.ndarray:
    """Grid steps from each reading to the next (the first reading takes one): at least one each."""
    steps = np.maximum(np.round(np.diff(t) * grid_hz).astype(np.int64), 1)
    return np.concatenate([[1], steps])


def fourier(t: np.ndarray, z: np.ndarray, params: FourierParams, causal: bool) -> np.ndarray:
    """Butterworth low-pass at `cutoff_hz` on a `grid_hz` time grid laid through the readings.

    Each reading ends its own run of grid steps (as many as the time since the previous reading
    spans), so the filter sees real time. Causal: the previous reading is held over the run and
    the reading itself enters at its end, so an output never depends on a later reading.
    Offline: the grid is linear between readings and filtered forwards and backwards (zero phase).
    """
    grid_hz = params.grid_hz
    sos = signal.butter(params.order, params.cutoff_hz, fs=grid_hz, output="sos")
    steps = _grid_steps(t, grid_hz)
    ends = np.cumsum(steps) - 1  # grid index of each reading
    if causal:
        held = np.repeat(np.concatenate([[z[0]], z[:-1]]), steps)
        held[ends] = z
        out, _ = signal.sosfilt(sos, held, zi=signal.sosfilt_zi(sos) * z[0])
        return out[ends]
    grid = np.interp(np.arange(ends[-1] + 1), ends, z)
    padlen = min(3 * (2 * len(sos) + 1), len(grid) - 1)
    return signal.sosfiltfilt(sos, grid, padlen=padlen)[ends]


def particle(t: np.ndarray, z: np.ndarray, params: ParticleParams, rng: np.random.Generator) -> np.ndarray:
    """Bootstrap particle filter of a random-walk level; the estimate is the weighted mean.

    Hand written (see the module docstring): particles spread by `process_sd_db_per_sqrt_s` times
    the square root of the time step, are weighted by a Gaussian likelihood of sd
    `measurement_sd_db`, and are resampled systematically after every reading.
    """
    n = params.particles
    q, r = params.process_sd_db_per_sqrt_s, params.measurement_sd_db
    # The first reading is the level's estimate, with the measurement's spread (as the Kalman filter).
    states = z[0] + r * rng.standard_normal(n)
    dt = np.diff(t, prepend=t[0])
    out = np.empty(len(z))
    out[0] = z[0]
    for k in range(1, len(z)):
        states = states + q * np.sqrt(dt[k]) * rng.standard_normal(n)
        log_w = -0.5 * ((z[k] - states) / r) ** 2
        w = np.exp(log_w - log_w.max())
        w /= w.sum()
        out[k] = w @ states
        cumulative = np.cumsum(w)
        cumulative[-1] = 1.0
        states = states[np.searchsorted(cumulative, (rng.random() + np.arange(n)) / n)]
    return out


def grey(t: np.ndarray, z: np.ndarray, params: GreyParams) -> np.ndarray:
    """GM(1,1) on the last `readings` readings, with unequal time steps; hand written.

    The series is shifted by `offset_db` to be positive (the model needs it). Accumulated
    x1(t_k) = sum of x0_i * dt_i; the whitening equation dx1/dt + a x1 = b is fitted by least
    squares over the window's background values (x1(t_k) + x1(t_k-1)) / 2, and the output is
    its derivative at the current reading, dx1/dt = -a (x1(t_1) - b/a) exp(-a (t - t_1)).
    """
    n, offset = params.readings, params.offset_db
    x0 = z + offset
    out = z.astype(np.float64).copy()
    for k in range(2, len(z)):
        lo = max(0, k - n + 1)
        tw, xw = t[lo:k + 1], x0[lo:k + 1]
        dt = np.maximum(np.diff(tw), 1e-3)
        dt = np.concatenate([[np.median(dt)], dt])
        x1 = np.cumsum(xw * dt)
        background = 0.5 * (x1[1:] + x1[:-1])
        design = np.column_stack([-background, np.ones(len(background))])
        (a, b), *_ = np.linalg.lstsq(design, xw[1:], rcond=None)
        if abs(a) < 1e-12:
            out[k] = b - offset
        else:
            out[k] = -a * (x1[0] - b / a) * np.exp(-a * (tw[-1] - tw[0])) - offset
    return out


def series_filter(settings: FilterSettings) -> Callable[[np.ndarray, np.ndarray, np.random.Generator], np.ndarray]:
    """The configured method as f(t_seconds, rssi, rng) -> filtered rssi, for one segment."""
    method, params, causal = settings.method, settings.params, settings.causal
    if method not in METHODS:
        raise FilterError(f"filter.method '{method}' is not one of {', '.join(METHODS)}")
    if method == "fourier" and params.cutoff_hz >= params.grid_hz / 2:
        raise FilterError(f"filter.fourier.cutoff_hz ({params.cutoff_hz}) must be below half of "
                          f"filter.fourier.grid_hz ({params.grid_hz}); raise grid_hz or lower the cut-off")
    if method in ("kalman", "moving_average", "fourier"):
        fn = {"kalman": kalman, "moving_average": moving_average, "fourier": fourier}[method]
        return lambda t, z, rng: fn(t, z, params, causal)
    if method == "particle":
        return lambda t, z, rng: particle(t, z, params, rng)
    if method == "grey":
        return lambda t, z, rng: grey(t, z, params)
    return lambda t, z, rng: z


def apply_filter(readings: pd.DataFrame, settings: FilterSettings) -> pd.DataFrame:
    """The readings table with `rssi` filtered per (gateway, beacon) series; rows keep their order.

    Method `none` returns the table unchanged. Otherwise `rssi` becomes float32 dBm; every other
    column is untouched. The particle filter's random draws are seeded by `particle.seed` and the
    series' names, so a series' output does not depend on the other series.
    """
    if settings.method == "none":
        return readings
    fn = series_filter(settings)
    # only the particle filter draws at random
    seed = settings.params.seed if settings.method == "particle" else None
    filtered = np.empty(len(readings))
    t_ns = readings["t"].to_numpy(dtype=np.int64)
    rssi = readings["rssi"].to_numpy(dtype=np.float64)
    for (gateway, beacon), rows in readings.groupby(SERIES, sort=True).indices.items():
        rows = rows[np.argsort(t_ns[rows], kind="stable")]
        rng = None if seed is None else np.random.default_rng(
            np.random.SeedSequence([seed, *f"{gateway}/{beacon}".encode()]))
        seg = segments(t_ns[rows], settings.max_gap_s)
        bounds = np.flatnonzero(np.diff(seg, prepend=-1, append=seg[-1] + 1))
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            part = rows[lo:hi]
            filtered[part] = fn((t_ns[part] - t_ns[part[0]]) / 1e9, rssi[part], rng)
    out = readings.copy()
    out["rssi"] = filtered.astype(np.float32)
    return out


def main(readings: str, output: str, settings: FilterSettings) -> None:
    """The rule's job: the session's readings filtered, written for the window step."""
    table = pd.read_parquet(readings)
    started = time.perf_counter()
    filtered = apply_filter(table, settings)
    elapsed = time.perf_counter() - started
    method = settings.method
    log.info("filter %s (%s): %d readings in %d series, %.2f s; at a segment start %s",
             method, "causal" if settings.causal or method in CAUSAL_ONLY else "offline",
             len(table), table.groupby(SERIES).ngroups, elapsed, METHOD_DOCS[method])
    write_table(filtered, output)
