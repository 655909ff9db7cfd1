"""Label flags, both sides: good labels lost where the camera height or the floor varies as in real
captures, and planted bad labels caught.

On a built project's SfM sessions (twin truth), each session's aligned labels and their evidence
are read as the poses step reads them (`poses.sfm_poses`), then changed the way a real capture
differs from the twin's steady robot camera on a flat floor, and flagged again (`flags.label_flags`
with the project's settings). A label is good when it lies within 0.5 m of the truth (the audit's
`BAD_LABEL_M`). The variations, each with its source:
- hand-held: camera heights spread +-0.22 m about the floor plane (uniform), as a hand-held phone
  capture of street photos was measured to spread;
- walking bob: +-2.5 cm at 1.8 Hz, the body's vertical excursion in walking (about 5 cm peak to
  peak, Saunders, Inman and Eberhart, J Bone Joint Surg 35-A, 1953) at a cadence of 108 steps/min;
- ramp: a 1:12 slope (the steepest ramp the 2010 ADA Standards allow, 405.2) rising up to 0.76 m
  (their largest rise of one run, 405.6) across the middle third of the session's x range.
Planted: every tenth good label moved 0.5, 0.75, 1 or 2 m in a random floor direction.

    .venv/bin/python benchmarks/label_flags.py PROJECT [PROJECT ...] [--seed 0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
import pycolmap
import yaml

from visrssi.core import config
from visrssi.sfm import poses
from visrssi.sfm.audit import BAD_LABEL_M
from visrssi.sfm.flags import label_flags
from visrssi.sfm.settings import PoseSettings

REPO_ROOT = Path(__file__).resolve().parents[1]
PLANTED_M = (0.5, 0.75, 1.0, 2.0)


def hand_held(table: pd.DataFrame, rng: np.random.Generator) -> pd.DataFrame:
    return table.assign(z=table["z"] + rng.uniform(-0.22, 0.22, len(table)))


def walking_bob(table: pd.DataFrame, rng: np.random.Generator) -> pd.DataFrame:
    t = table["t"].to_numpy() / 1e9
    return table.assign(z=table["z"] + 0.025 * np.sin(2 * np.pi * 1.8 * t + rng.uniform(0, 2 * np.pi)))


def ramp(table: pd.DataFrame, rng: np.random.Generator) -> pd.DataFrame:
    low, high = table["x"].quantile([1 / 3, 2 / 3])
    return table.assign(z=table["z"] + np.clip((table["x"] - low) / 12, 0, min(0.76, (high - low) / 12)))


VARIATIONS = {"as built": lambda table, rng: table, "hand-held": hand_held, "walking bob": walking_bob, "ramp": ramp}


def project_config(project: Path) -> dict:
    """The project's config.yaml, or for a benchmark's work folder (benchmarks/out/...) this
    checkout's config.yaml under the folder's bench.yaml."""
    if (project / "config.yaml").exists():
        return config.load(project / "config.yaml")
    bench = project / "bench.yaml"
    return config.load(REPO_ROOT / "config.yaml", overrides=yaml.safe_load(bench.read_text()) if bench.exists() else {})


def session_labels(project: Path, session: str, settings: PoseSettings) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The session's placed labels in time order with their 2-D error against the truth, and the
    evidence the flags read, as the poses step builds them."""
    sfm = project / "results" / "sfm" / session
    table = poses.sfm_poses(sfm / "aligned", sfm / "keyframes.parquet", session, settings, sfm / "sparse",
                            sfm / "map.json")
    placed = table.loc[table["source"].isin(["sfm", "flagged"]), ["image", "t", "x", "y", "z"]].reset_index(drop=True)
    truth = pd.read_parquet(project / "data/raw/truth" / f"{session}.parquet")
    truth = truth.loc[truth["kind"] == "image", ["image", "x", "y"]]
    both = placed.merge(truth, on="image", suffixes=("", "_truth"))
    placed["error_m"] = np.hypot(both["x"] - both["x_truth"], both["y"] - both["y_truth"])
    evidence = poses.label_evidence(pycolmap.Reconstruction(sfm / "sparse"), placed[["image", "x", "y", "z"]],
                                    session, sfm / "map.json")
    return placed, evidence


def measure(projects: list[Path], seed: int) -> None:
    rng = np.random.default_rng(seed)
    lost = {name: [0, 0] for name in VARIATIONS}
    caught = {offset: [0, 0] for offset in PLANTED_M}
    for project in projects:
        settings = PoseSettings.from_config(project_config(project))
        for session_dir in sorted((project / "results" / "sfm").glob("*/aligned")):
            session = session_dir.parent.name
            placed, evidence = session_labels(project, session, settings)
            good = (placed["error_m"] <= BAD_LABEL_M).to_numpy()
            columns = ["image", "t", "x", "y", "z"]
            for name, vary in VARIATIONS.items():
                flags = label_flags(vary(placed[columns], rng), evidence, settings)
                lost[name][0] += int(((flags != "") & good).sum())
                lost[name][1] += int(good.sum())
            rows = np.flatnonzero(good)[5::10]
            for offset in PLANTED_M:
                angle = rng.uniform(0, 2 * np.pi, len(rows))
                moved = placed[columns].copy()
                moved.loc[rows, "x"] += offset * np.cos(angle)
                moved.loc[rows, "y"] += offset * np.sin(angle)
                flags = label_flags(moved, evidence, settings)
                caught[offset][0] += int((flags.iloc[rows] != "").sum())
                caught[offset][1] += len(rows)
            print(f"{project.name}/{session}: {len(placed)} labels, {int((~good).sum())} more than "
                  f"{BAD_LABEL_M} m off as built", flush=True)
    print("\n| variation | good labels | flagged (lost) | share |\n|---|---|---|---|")
    for name, (flagged, total) in lost.items():
        print(f"| {name} | {total} | {flagged} | {flagged / max(total, 1):.1%} |")
    print("\n| planted offset | planted | caught | share |\n|---|---|---|---|")
    for offset, (hit, total) in caught.items():
        print(f"| {offset} m | {total} | {hit} | {hit / max(total, 1):.1%} |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("projects", type=Path, nargs="+")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    measure(args.projects, args.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
