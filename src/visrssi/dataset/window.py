"""Per-second windows: one row per (target beacon, window) with aggregated RSSI per gateway and
the robot's position at the window centre.

Time base: the collector's clock. A reading's `t` comes from its gateway's clock, which may be off
by seconds; `received_at` is stamped by the collector, which also stamps the images. Per gateway we
estimate the offset as the median over its POSTs of (latest reading in the POST - received_at) and
subtract it, so every gateway's readings and the image poses share one clock. The latest reading of
a POST is the one closest to the upload, which keeps the bias of the estimate to the upload latency.
"""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from visrssi.contract.site import Site, load_site
from visrssi.dataset.contract import count_columns, rssi_columns
from visrssi.dataset.io import write_table
from visrssi.dataset.settings import WindowSettings

log = logging.getLogger(__name__)

class WindowError(ValueError):
    """The session cannot be windowed; the message names it and says what to check."""


def clock_offsets(readings: pd.DataFrame, gateway_macs: list[str]) -> np.ndarray:
    """Offset of each gateway's clock from the collector's (ns, site order); 0 when unheard."""
    posts = readings.groupby("seq", sort=False).agg(gateway=("gateway", "first"), t=("t", "max"),
                                                    received_at=("received_at", "first"))
    lag = (posts["t"] - posts["received_at"]).groupby(posts["gateway"]).median()
    return lag.reindex(gateway_macs).fillna(0).round().to_numpy(dtype=np.int64)


def position_at(poses: pd.DataFrame, times: np.ndarray, max_gap_ns: int) -> np.ndarray:
    """(x, y) at `times`, linear between the two images around each time.

    NaN where either image is unregistered (the interpolate step bridges those, with a flag),
    where the images are more than `max_gap_ns` apart, and outside the images' span.
    """
    if len(poses) == 0:
        return np.full((len(times), 2), np.nan)
    order = np.argsort(poses["t"].to_numpy(), kind="stable")
    t_img = poses["t"].to_numpy(dtype=np.int64)[order]
    xy = poses[["x", "y"]].to_numpy(dtype=np.float64)[order]
    xy[~poses["registered"].to_numpy(dtype=bool)[order]] = np.nan
    after = np.searchsorted(t_img, times, side="right")
    before = after - 1
    inside = (before >= 0) & (after < len(t_img))
    b = np.clip(before, 0, len(t_img) - 1)
    a = np.clip(after, 0, len(t_img) - 1)
    span = (t_img[a] - t_img[b]).astype(np.float64)
    frac = np.divide((times - t_img[b]).astype(np.float64), span, out=np.zeros_like(span), where=span > 0)
    between = xy[b] + frac[:, None] * (xy[a] - xy[b])
    # A window centred exactly on an image takes that image's pose, whatever its neighbour.
    on_image = (before >= 0) & (t_img[b] == times)
    result = np.where(on_image[:, None], xy[b], between)
    ok = on_image | (inside & (span <= max_gap_ns))
    result[~ok] = np.nan
    return result


def _aggregate(keys: np.ndarray, rssi: np.ndarray, size: int, agg: str) -> tuple[np.ndarray, np.ndarray]:
    """Aggregated RSSI (NaN when unheard) and reading count per key in [0, size)."""
    count = np.bincount(keys, minlength=size)
    if agg == "mean":
        total = np.bincount(keys, weights=rssi, minlength=size)
        with np.errstate(invalid="ignore", divide="ignore"):
            return total / count, count
    # Readings are in time order, so "last" is the latest reading of the window.
    grouped = pd.Series(rssi).groupby(keys, sort=False).agg(agg)
    values = np.full(size, np.nan)
    values[grouped.index.to_numpy()] = grouped.to_numpy()
    return values, count


def window_session(readings: pd.DataFrame, poses: pd.DataFrame, site: Site, session: str,
                   settings: WindowSettings) -> pd.DataFrame:
    """The windows table of one session (docs/artifacts.md), rows ordered by beacon then time."""
    gateway_macs = [g.mac for g in site.gateways]
    targets = site.target_beacons
    if not targets:
        raise WindowError("site.json lists no beacon with role 'target'; mark the robot's beacons")
    t = readings["t"].to_numpy(dtype=np.int64)
    gateway = pd.Index(gateway_macs).get_indexer(readings["gateway"]).astype(np.int64)
    if settings.clock == "collector":
        offsets = clock_offsets(readings, gateway_macs)
        log.info("%s: gateway clock offsets (ms): %s", session,
                 ", ".join(f"{g.name} {o / 1e6:+.0f}" for g, o in zip(site.gateways, offsets)))
        t = t - offsets[gateway]
    beacon = pd.Index(targets).get_indexer(readings["beacon"]).astype(np.int64)  # -1: not a target
    heard = (beacon >= 0) & (gateway >= 0)
    if not heard.any():
        raise WindowError(f"session {session}: no readings from the target beacons "
                          f"{', '.join(targets)}; check their role in site.json and the parse report")
    t, gateway, beacon = t[heard], gateway[heard], beacon[heard]
    rssi = readings["rssi"].to_numpy(dtype=np.float64)[heard]
    order = np.argsort(t, kind="stable")
    t, gateway, beacon, rssi = t[order], gateway[order], beacon[order], rssi[order]

    width = settings.ns
    start = (t[0] // width) * width  # windows aligned to whole multiples of the width since the epoch
    n_windows = int((t[-1] - start) // width) + 1
    n_gw, n_beacons = len(gateway_macs), len(targets)
    keys = (beacon * n_windows + (t - start) // width) * n_gw + gateway
    values, count = _aggregate(keys, rssi, n_beacons * n_windows * n_gw, settings.agg)

    centres = start + np.arange(n_windows, dtype=np.int64) * width + width // 2
    xy = position_at(poses, centres, int(round(settings.max_gap_s * 1e9)))
    names = site.gateway_names
    table = pd.DataFrame({
        "session": pd.Series([session] * (n_beacons * n_windows), dtype="string"),
        "beacon": pd.Series(np.repeat(np.asarray(targets, dtype=object), n_windows), dtype="string"),
        "t": np.tile(centres, n_beacons),
    })
    table[rssi_columns(names)] = values.reshape(-1, n_gw).astype(np.float32)
    table[count_columns(names)] = count.reshape(-1, n_gw).astype(np.int32)
    table["x"] = np.tile(xy[:, 0], n_beacons)
    table["y"] = np.tile(xy[:, 1], n_beacons)
    return table


def main(readings: str, poses: str, site: str, output: str, session: str, settings: WindowSettings) -> None:
    table = window_session(pd.read_parquet(readings), pd.read_parquet(poses), load_site(site), session,
                           settings)
    log.info("%s: %d windows (%d beacons)", session, len(table), table["beacon"].nunique())
    write_table(table, output)
