"""Write the twin as the raw-data contract (docs/data-format.md), without Snakemake.

    settings = TwinSessionSettings.from_config(config)
    write_site(settings, raw_dir)                       site.json, reference images, locations.txt
    write_session(settings, "s01", raw_dir, threads=2)  session.json, payloads.jsonl, images/, truth
                                                        (poses, per reading the noise-free RSSI, and
                                                        the session's twin.changes as applied)
    write_dataset(settings, 2, raw_dir, threads=2)      all of it: the site and sessions s01, s02
    main(settings, site_json=...) / main(settings, session_json=..., session="s01")
                                                        the twin_site and twin_session steps

A session's content depends only on the seed, the session id and the other twin keys, never on
how many sessions there are.
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import re
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from tqdm import tqdm

from visrssi.contract.sessions import twin_session_ids
from visrssi.twin import changes as site_changes
from visrssi.twin.degrade import Degrader, FrameMotion, session_exposure
from visrssi.twin.payloads import payload_lines
from visrssi.twin.radio import Receptions, SiteRadio, Uploads, simulate, site_radio
from visrssi.twin.render import Camera, Renderer
from visrssi.twin.settings import TwinSessionSettings, TwinSiteSettings
from visrssi.twin.trajectory import Trajectory, walk
from visrssi.twin.world import World, load_world

log = logging.getLogger(__name__)

FIRST_SESSION_START = np.datetime64("2026-12-01T09:00:00", "ns")
STILL = FrameMotion(0.0, 0.0, 0.0, (1.0, 1.0, 1.0))


class Twin:
    """The site-level parts of the twin, built lazily from its settings (a session's settings also
    give the radio). With `session`, the world is as it stood in that session: its `twin.changes`
    applied; without, as surveyed (site.json, the reference images)."""

    def __init__(self, settings: TwinSiteSettings, session: str | None = None):
        self.settings = settings
        self.seed = int(settings.seed)
        self.changes = (site_changes.for_session(settings.changes, session)
                        if session is not None and isinstance(settings, TwinSessionSettings) else [])

    @cached_property
    def world(self) -> World:
        return load_world(self.settings.world, self.settings.world_overrides, self.changes)

    def changes_truth(self) -> list[dict]:
        """What changed in this session, as applied (positions before and after)."""
        surveyed = load_world(self.settings.world, self.settings.world_overrides)
        return site_changes.apply(surveyed.spec, self.changes)[1]

    @cached_property
    def camera(self) -> Camera:
        return Camera.from_config(self.settings.camera)

    @cached_property
    def renderer(self) -> Renderer:
        return Renderer(self.world, self.camera, self.seed, self.settings.camera.texels_per_m)

    @cached_property
    def degrader(self) -> Degrader:
        return Degrader(self.camera, self.settings.degrade)

    @cached_property
    def radio(self) -> SiteRadio:
        surveyed = load_world(self.settings.world, self.settings.world_overrides).gateways
        return site_radio(self.world, self.settings.radio, self.seed,
                          np.array([g.position for g in surveyed], float))

    def frame_jpeg(self, pose, motion: FrameMotion = STILL, rng: np.random.Generator | None = None) -> bytes:
        """One degraded JPEG frame for a camera pose (x, y, z, yaw in radians)."""
        rgb = self.renderer.render(*pose)
        return self.degrader.encode(self.degrader.apply(rgb, motion, rng or np.random.default_rng(0)))

    def site_json(self) -> dict:
        w = self.world
        return {
            "site": w.name,
            "gateways": [{"mac": g.mac, "name": g.name, "position": [float(v) for v in g.position]}
                         for g in w.gateways],
            "beacons": [{"mac": b.mac, "role": b.role, "advertising_interval_ms": b.advertising_interval_ms}
                        for b in w.beacons],
            "camera": self.camera.site_json(self.settings.degrade.radial_k1 if self.settings.degrade.enabled
                                            else 0.0),
            "floor_plan": w.floor_plan().as_json(),
        }


@dataclass(frozen=True)
class SessionPlan:
    """What happens in a session, before any file is written; times in seconds from its start."""

    session: str
    start_ns: int
    duration_s: float
    trajectory: Trajectory
    receptions: Receptions
    uploads: Uploads
    frame_times_s: np.ndarray
    image_names: list[str]

    def frame_poses(self, camera_height: float) -> np.ndarray:
        x, y, yaw = self.trajectory.camera_at(self.frame_times_s)
        return np.column_stack([x, y, np.full(len(x), camera_height), yaw])


def _session_streams(seed: int, session: str) -> list[np.random.Generator]:
    """Independent generators for the robot, the radio, the start time and the camera drift."""
    root = np.random.SeedSequence([seed, *session.encode()])
    return [np.random.default_rng(s) for s in root.spawn(4)]


def capture_times(received_at: np.ndarray, duration_s: float, camera_hz: float) -> np.ndarray:
    """When the collector takes pictures: at the first POST after each camera tick, as the
    original Raspberry Pi did, so an image's time is the `received_at` of the first POST naming it.
    A tick with no POST before the next one takes no picture."""
    ticks = np.arange(int(np.floor(duration_s * camera_hz + 1e-9))) / camera_hz
    first = np.searchsorted(received_at, ticks)
    taken = first < len(received_at)
    taken[taken] &= received_at[first[taken]] < ticks[taken] + 1.0 / camera_hz
    return received_at[first[taken]]


def plan_session(twin: Twin, session: str) -> SessionPlan:
    """A session's walk, everything its gateways upload and when the camera fires; no files."""
    if not re.fullmatch(r"s\d+", session):
        raise ValueError(f"twin session ids look like s01, s02, ...; got {session!r}")
    robot_rng, radio_rng, start_rng, _ = _session_streams(twin.seed, session)
    duration = float(twin.settings.duration_s)
    start = (FIRST_SESSION_START + np.timedelta64(int(session[1:]) - 1, "D")
             + np.timedelta64(int(start_rng.integers(0, 120)), "m"))
    trajectory = walk(twin.world, duration, twin.settings.robot, robot_rng, twin.seed)
    receptions, uploads = simulate(twin.world, twin.radio, twin.settings.radio, trajectory, duration, radio_rng)
    frames = capture_times(uploads.received_at, duration, twin.settings.camera_hz)
    return SessionPlan(session, int(start.astype(np.int64)), duration, trajectory, receptions, uploads,
                       frames, [f"images/{k + 1:06d}.jpg" for k in range(len(frames))])


def _iso(ns: int) -> str:
    return str(np.datetime64(ns, "ns").astype("datetime64[s]")) + "Z"


# Rendering workers inherit the twin (its texture atlas) by fork instead of rebuilding it.
_WORKER_TWIN: Twin | None = None


def _render_task(task) -> None:
    path, pose, motion, seed_words = task
    rng = np.random.default_rng(np.random.SeedSequence(seed_words))
    Path(path).write_bytes(_WORKER_TWIN.frame_jpeg(pose, motion, rng))


def render_frames(twin: Twin, tasks: list, threads: int, desc: str) -> None:
    """Render (path, pose, motion, seed words) tasks, in `threads` processes, with progress."""
    global _WORKER_TWIN
    _WORKER_TWIN = twin
    _ = twin.renderer  # build the atlas once, before forking
    cv2.setNumThreads(1)
    progress = dict(total=len(tasks), desc=desc, unit="frame", mininterval=2.0)
    if threads <= 1 or len(tasks) < 2:
        for task in tqdm(tasks, **progress):
            _render_task(task)
        return
    with multiprocessing.get_context("fork").Pool(threads) as pool:
        for _ in tqdm(pool.imap_unordered(_render_task, tasks, chunksize=2), **progress):
            pass


def write_site(settings: TwinSiteSettings, raw_dir: str | Path, threads: int = 1) -> None:
    twin = Twin(settings)
    raw = Path(raw_dir)
    images = raw / "reference" / "images"
    images.mkdir(parents=True, exist_ok=True)
    (raw / "site.json").write_text(json.dumps(twin.site_json(), indent=2) + "\n")
    poses = twin.world.reference_poses.copy()
    poses[:, 3] = np.radians(poses[:, 3])
    names = [f"ref{i + 1:02d}.jpg" for i in range(len(poses))]
    tasks = [(images / name, tuple(pose), STILL, [twin.seed, 0xEEF, i]) for i, (name, pose) in
             enumerate(zip(names, poses))]
    render_frames(twin, tasks, threads, "reference images")
    (raw / "reference" / "locations.txt").write_text(
        "".join(f"{n} {p[0]:.4f} {p[1]:.4f} {p[2]:.4f}\n" for n, p in zip(names, poses)))


def truth_table(plan: SessionPlan, camera_height: float) -> pd.DataFrame:
    seconds = np.arange(0, int(np.floor(plan.duration_s)) + 1, dtype=float)
    fx, fy, fyaw = plan.trajectory.camera_at(plan.frame_times_s)
    sx, sy, syaw = plan.trajectory.camera_at(seconds)
    times = np.concatenate([plan.frame_times_s, seconds])
    n_img = len(plan.frame_times_s)
    return pd.DataFrame({
        "kind": ["image"] * n_img + ["second"] * len(seconds),
        "t": plan.start_ns + np.round(times * 1e9).astype(np.int64),
        "image": pd.array(plan.image_names + [None] * len(seconds), dtype="string"),
        "x": np.concatenate([fx, sx]), "y": np.concatenate([fy, sy]),
        "z": np.full(len(times), camera_height), "yaw": np.concatenate([fyaw, syaw]),
    })


def rssi_truth_table(twin: Twin, plan: SessionPlan) -> pd.DataFrame:
    """Per reading in the payloads, its noise-free RSSI (docs/twin.md); for measurement only.

    A reading is named as parse names it: the upload's `seq`, its gateway and beacon, and
    `occurrence` (0, 1, ... for the beacon's readings in that upload, in the order written).
    """
    rec = plan.receptions
    gateway = np.array([g.mac for g in twin.world.gateways], dtype=object)[rec.gateway]
    beacon = np.array([e.mac for e in twin.radio.emitters], dtype=object)[rec.emitter]
    seq = rec.upload + 1
    table = pd.DataFrame({
        "seq": seq, "gateway": pd.array(gateway, dtype="string"), "beacon": pd.array(beacon, dtype="string"),
        "t": plan.start_ns + np.round(rec.t_true * 1e9).astype(np.int64),
        "rssi": rec.rssi.astype(np.int16),
        "mean_dbm": rec.mean_dbm.astype(np.float32), "shadowed_dbm": rec.shadowed_dbm.astype(np.float32),
    })
    table.insert(3, "occurrence", table.groupby(["seq", "beacon"], sort=False).cumcount().astype(np.int32))
    return table


def write_session(settings: TwinSessionSettings, session: str, raw_dir: str | Path, threads: int = 1) -> None:
    twin = Twin(settings, session)
    raw = Path(raw_dir)
    plan = plan_session(twin, session)
    camera_rng = _session_streams(twin.seed, session)[3]
    folder = raw / "sessions" / session
    images = folder / "images"
    images.mkdir(parents=True, exist_ok=True)
    for stale in images.glob("*.jpg"):  # frames of an earlier, longer run would contradict the payloads
        stale.unlink()

    lines = payload_lines(twin.world, twin.radio, plan.receptions, plan.uploads, plan.start_ns,
                          plan.image_names, plan.frame_times_s)
    (folder / "payloads.jsonl").write_text("".join(line + "\n" for line in lines))
    log.info("%s: %d uploads, %d readings, %d frames", session, len(lines), len(plan.receptions.rssi),
             len(plan.image_names))

    truth = raw / "truth"
    truth.mkdir(parents=True, exist_ok=True)
    truth_table(plan, twin.world.camera_height).to_parquet(truth / f"{session}.parquet", index=False)
    (truth / "rssi").mkdir(exist_ok=True)
    rssi_truth_table(twin, plan).to_parquet(truth / "rssi" / f"{session}.parquet", index=False)
    (truth / "changes").mkdir(exist_ok=True)
    (truth / "changes" / f"{session}.json").write_text(
        json.dumps({"session": session, "changes": twin.changes_truth()}, indent=2) + "\n")

    end_ns = plan.start_ns + int(round(plan.duration_s * 1e9))
    meta = {
        "session": session, "start_time": _iso(plan.start_ns), "end_time": _iso(end_ns),
        "camera": twin.site_json()["camera"],
        "notes": f"synthetic twin of {twin.world.name}, seed {twin.seed}"
                 + ("" if settings.render else "; rendering off, so images/ is empty"),
        "twin": {"seed": twin.seed, "world": twin.world.name, "camera_hz": settings.camera_hz,
                 "rendered": bool(settings.render), "frames": len(plan.image_names)},
    }
    (folder / "session.json").write_text(json.dumps(meta, indent=2) + "\n")
    if not settings.render:
        return
    ev, wb = session_exposure(camera_rng, plan.frame_times_s, settings.degrade)
    speed, yaw_rate = plan.trajectory.motion_at(plan.frame_times_s)
    poses = plan.frame_poses(twin.world.camera_height)
    tasks = [(folder / name, tuple(poses[k]), FrameMotion(speed[k], yaw_rate[k], ev[k], tuple(wb[k])),
              [twin.seed, *session.encode(), 0xF4A3, k]) for k, name in enumerate(plan.image_names)]
    render_frames(twin, tasks, threads, f"{session} frames")


def write_dataset(settings: TwinSessionSettings, sessions: int, raw_dir: str | Path, threads: int = 1) -> list[str]:
    """The whole raw dataset: the site and `sessions` sessions; returns the session ids."""
    write_site(settings, raw_dir, threads)
    ids = twin_session_ids(sessions)
    for session in ids:
        write_session(settings, session, raw_dir, threads)
    return ids


def main(settings: TwinSiteSettings, threads: int = 1, site_json: str | Path | None = None,
         session_json: str | Path | None = None, session: str | None = None) -> None:
    """One twin rule's job, named by its output: the site (`site_json`, <raw>/site.json) or one
    session (`session_json`, <raw>/sessions/<session>/session.json)."""
    if session_json is None:
        write_site(settings, Path(site_json).parent, threads)
    else:
        write_session(settings, session, Path(session_json).parents[2], threads)
