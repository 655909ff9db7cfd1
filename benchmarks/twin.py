"""Twin benchmark: rendering cost per frame, payload generation at paper scale, the default twin.

Prints each figure next to its goal and as a ratio to a baseline measured in the same
run: one JPEG encode of a 640x480 frame (the least work any camera pipeline does per frame).
It also prints how hard the radio is: a 5-NN fingerprint on 1-s mean RSSI, trained on one 30-min
session and tested on another, against predicting the mean position. Usage:

    .venv/bin/python benchmarks/twin.py [--frames 20] [--skip-default]
"""

from __future__ import annotations

import argparse
import tempfile
import time

import cv2
import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from visrssi.core import config
from visrssi.twin import writer
from visrssi.twin.settings import TwinSessionSettings


def timed(fn, *args, **kwargs) -> float:
    start = time.perf_counter()
    fn(*args, **kwargs)
    return time.perf_counter() - start


def jpeg_baseline_ms(frame: np.ndarray, repeats: int = 20) -> float:
    bgr = np.ascontiguousarray(frame[..., ::-1])
    return 1000 * timed(lambda: [cv2.imencode(".jpg", bgr) for _ in range(repeats)]) / repeats


def fingerprints(twin: writer.Twin, session: str, unheard_dbm: float = -105.0):
    """1-s mean RSSI per (target beacon, second) and gateway, with the true position mid-second."""
    plan = writer.plan_session(twin, session)
    rec = plan.receptions
    target = np.array([e.target for e in twin.radio.emitters])[rec.emitter]
    keep = target >= 0
    table = pd.DataFrame({"beacon": target[keep], "second": np.floor(rec.t_true[keep]).astype(int),
                          "gateway": rec.gateway[keep], "rssi": rec.rssi[keep]})
    wide = table.groupby(["beacon", "second", "gateway"]).rssi.mean().unstack("gateway")
    x, y, _ = plan.trajectory.camera_at(wide.index.get_level_values("second").to_numpy() + 0.5)
    return wide.fillna(unheard_dbm).to_numpy(), np.column_stack([x, y])


def knn_difficulty(k: int = 5) -> tuple[float, float]:
    twin = writer.Twin(TwinSessionSettings.from_config(
        config.load(overrides={"twin": {"duration_s": 1800.0, "render": False}})))
    train_x, train_y = fingerprints(twin, "s01")
    test_x, test_y = fingerprints(twin, "s02")
    _, idx = cKDTree(train_x).query(test_x, k=k)
    knn = np.linalg.norm(train_y[idx].mean(axis=1) - test_y, axis=1).mean()
    centre = np.linalg.norm(train_y.mean(axis=0) - test_y, axis=1).mean()
    return float(knn), float(centre)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--skip-default", action="store_true", help="skip the default twin's wall time")
    args = parser.parse_args()
    cv2.setNumThreads(1)

    twin = writer.Twin(TwinSessionSettings.from_config(config.load()))
    atlas_s = timed(lambda: twin.renderer)
    plan = writer.plan_session(twin, "s01")
    poses = plan.frame_poses(twin.world.camera_height)[: args.frames]
    twin.frame_jpeg(tuple(poses[0]))  # warm caches
    render_s = timed(lambda: [twin.renderer.render(*p) for p in poses]) / len(poses)
    frame_s = timed(lambda: [twin.frame_jpeg(tuple(p), rng=np.random.default_rng(0)) for p in poses]) / len(poses)
    baseline_ms = jpeg_baseline_ms(twin.degrader.apply(twin.renderer.render(*poses[0]), writer.STILL,
                                                       np.random.default_rng(0)))
    print(f"baseline: JPEG encode of one 640x480 frame       {baseline_ms:7.1f} ms")
    print(f"texture atlas build (once per process)           {atlas_s:7.2f} s")
    print(f"render only, per frame, 1 core                   {1000 * render_s:7.1f} ms "
          f"({1000 * render_s / baseline_ms:.1f}x baseline)")
    print(f"render + degrade + JPEG, per frame, 1 core       {1000 * frame_s:7.1f} ms "
          f"({1000 * frame_s / baseline_ms:.1f}x baseline; goal <= 150 ms: "
          f"{'met' if frame_s <= 0.150 else 'MISSED'})")

    with tempfile.TemporaryDirectory() as tmp:
        paper = TwinSessionSettings.from_config(
            config.load(overrides={"twin": {"duration_s": 1800.0, "render": False}}))
        payload_s = timed(writer.write_session, paper, "s01", tmp)
        lines = sum(1 for _ in open(f"{tmp}/sessions/s01/payloads.jsonl"))
        print(f"30-min session without rendering ({lines} POSTs)  {payload_s:7.2f} s "
              f"({1000 * payload_s / baseline_ms:.0f}x baseline; goal <= 5 s: "
              f"{'met' if payload_s <= 5 else 'MISSED'})")

    knn, centre = knn_difficulty()
    print(f"radio difficulty: 5-NN mean error, 30-min s01 -> s02  {knn:7.2f} m "
          f"({knn / centre:.2f}x the mean-position baseline of {centre:.2f} m; original work ~2 m)")

    if args.skip_default:
        return
    with tempfile.TemporaryDirectory() as tmp:
        default = config.load(overrides={"raw_dir": tmp})
        t = default["twin"]
        wall_s = timed(writer.write_dataset, TwinSessionSettings.from_config(default), t["sessions"], tmp, threads=2)
        frames = int(t["sessions"] * t["duration_s"] * t["camera_hz"])
        print(f"default twin ({t['sessions']} x {t['duration_s']:.0f} s at {t['camera_hz']} Hz = {frames} frames "
              f"+ {len(twin.world.reference_poses)} references), 2 processes  {wall_s:7.1f} s "
              f"({1000 * wall_s / baseline_ms:.0f}x baseline; goal <= 90 s: {'met' if wall_s <= 90 else 'MISSED'})")


if __name__ == "__main__":
    main()
