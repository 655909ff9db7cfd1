"""Step 1: check every image of a session and pick the keyframes that SfM reconstructs.

A collector may store an image with every POST, far more than SfM needs. Keyframes are chosen
  - by `time`: the image nearest to each multiple of `interval_s` (robust to POST jitter), or
  - by `motion`: a new keyframe once the sparse optical flow from the last keyframe reaches
    `min_flow_px` (or tracking breaks down), and at least every `max_interval_s`, or
  - `all` images.
The other images get their pose later: registered into the model or interpolated by time
(`keyframes.others`, see docs/sfm.md for the measurement behind the default).
"""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from tqdm import tqdm

from visrssi.contract.site import load_site
from visrssi.sfm.images import check_image
from visrssi.sfm.settings import KeyframeSettings

log = logging.getLogger(__name__)

KEYFRAMES_SCHEMA = {"image": "string", "t": "int64", "usable": "bool", "reason": "string",
                    "keyframe": "bool"}

# Sparse optical flow for `motion` selection: corners on the last keyframe, tracked by
# pyramidal Lucas-Kanade. Below `min_tracked` of the corners surviving, the view has changed
# too much to measure, which is itself enough motion for a new keyframe.
FLOW = {"max_corners": 400, "quality": 0.01, "min_distance_px": 8, "min_tracked": 0.5,
        "window_px": 21, "pyramid_levels": 3}


def nearest_to_grid(t: np.ndarray, interval_ns: int) -> np.ndarray:
    """Indices into sorted `t` of the image nearest to each multiple of the interval from t[0]."""
    if len(t) == 0:
        return np.zeros(0, dtype=int)
    # The grid runs half an interval past the last image, so jitter cannot drop it.
    targets = t[0] + interval_ns * np.arange((t[-1] - t[0] + interval_ns // 2) // interval_ns + 1)
    right = np.searchsorted(t, targets).clip(0, len(t) - 1)
    left = (right - 1).clip(0)
    nearest = np.where(np.abs(t[left] - targets) <= np.abs(t[right] - targets), left, right)
    return np.unique(nearest)


class _FlowTracker:
    """Median sparse optical flow from the last keyframe to the current image, in pixels."""

    def __init__(self):
        self.reference: np.ndarray | None = None
        self.corners: np.ndarray | None = None

    def restart(self, pixels: np.ndarray) -> None:
        self.reference = pixels
        self.corners = cv2.goodFeaturesToTrack(pixels, FLOW["max_corners"], FLOW["quality"],
                                               FLOW["min_distance_px"])

    def flow_px(self, pixels: np.ndarray) -> float:
        if self.corners is None or len(self.corners) == 0:
            return np.inf
        window = (FLOW["window_px"], FLOW["window_px"])
        moved, status, _ = cv2.calcOpticalFlowPyrLK(self.reference, pixels, self.corners, None,
                                                    winSize=window, maxLevel=FLOW["pyramid_levels"])
        tracked = status.ravel() == 1
        if tracked.mean() < FLOW["min_tracked"]:
            return np.inf
        return float(np.median(np.linalg.norm((moved - self.corners)[tracked].reshape(-1, 2), axis=1)))


def select_keyframes(images: pd.DataFrame, session_dir: Path | str, settings: KeyframeSettings,
                     expected_size: tuple[int, int] | None = None) -> pd.DataFrame:
    """One row per image of the parse table (`image`, `t`), flagged usable (with a reason if not)
    and keyframe. `settings` holds the `keyframes.*` keys; `expected_size` is the site camera's."""
    session_dir = Path(session_dir)
    method = settings.select
    images = images.sort_values(["t", "image"]).reset_index(drop=True)
    reasons: list[str | None] = []
    keyframe = np.zeros(len(images), dtype=bool)
    tracker = _FlowTracker()
    last_keyframe_t = None
    max_interval_ns = settings.max_interval_s * 1e9
    for i, row in enumerate(tqdm(images.itertuples(), total=len(images), desc="check images",
                                 unit="image", mininterval=2)):
        pixels, reason = check_image(session_dir / row.image, expected_size)
        reasons.append(reason)
        if reason is not None or method != "motion":
            continue
        if (last_keyframe_t is None or row.t - last_keyframe_t >= max_interval_ns
                or tracker.flow_px(pixels) >= settings.min_flow_px):
            keyframe[i] = True
            last_keyframe_t = row.t
            tracker.restart(pixels)
    usable = np.array([r is None for r in reasons], dtype=bool)
    if method == "all":
        keyframe = usable.copy()
    elif method == "time":
        usable_idx = np.flatnonzero(usable)
        interval_ns = int(settings.interval_s * 1e9)
        keyframe[usable_idx[nearest_to_grid(images["t"].to_numpy()[usable_idx], interval_ns)]] = True
    for image, reason in zip(images["image"], reasons):
        if reason is not None:
            log.warning("skipping %s: %s", session_dir / image, reason)
    log.info("%s: %d images, %d usable, %d keyframes (%s)", session_dir, len(images), usable.sum(),
             keyframe.sum(), method)
    table = pd.DataFrame({"image": images["image"], "t": images["t"], "usable": usable,
                          "reason": reasons, "keyframe": keyframe})
    return table.astype(KEYFRAMES_SCHEMA)


def main(images_table: Path | str, session_dir: Path | str, site_path: Path | str,
         output: Path | str, settings: KeyframeSettings) -> pd.DataFrame:
    """The rule's step: read the parse rule's image table, select, write the keyframes table."""
    camera = load_site(site_path).camera
    expected_size = (camera["width"], camera["height"]) if camera else None
    table = select_keyframes(pd.read_parquet(images_table), session_dir, settings, expected_size)
    if not table["keyframe"].any():
        raise ValueError(f"{session_dir}: no usable image to reconstruct "
                         f"({(~table['usable']).sum()} of {len(table)} unusable; see the log for reasons)")
    table.to_parquet(output, index=False)
    return table
