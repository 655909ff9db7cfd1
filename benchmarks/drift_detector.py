"""Drift between sessions as a detector: how often a change of the site is flagged where it
happened and nowhere else, and how often an unchanged site raises any flag (docs/coverage.md).

Per twin seed, one radio-only build (`twin.render: false`, `poses.source: truth`) of 9 sessions:
s01-s04 as surveyed, and one changed session per scenario, each with the twin's physics
(visrssi.twin.changes):

    s05-s07  gw2 moved 1, 2 and 3 m along the wall
    s08      gw4 switched off for the session
    s09      the door of the office's north wall closed (a plaster box, 3.4 dB COST-231 loss)

A scenario is a 4-session site: s01-s03 with the changed session (the unchanged one: s01-s04).
Its flags come from the pipeline's own drift test (visrssi.dataset.drift.session_table) with the
settings of config.yaml, the level fixed there in advance. A move or a switched-off gateway counts
as found when exactly (its session, its gateway) is flagged; a door, which changes every gateway
whose rays cross it, when at least one flag is raised and all lie in its session.

The data are sized here (sessions, seconds, seeds); the stages' settings stay config.yaml's. The
builds are kept under --workdir, so a second run with the same arguments only re-tests. Usage:

    .venv/bin/python benchmarks/drift_detector.py [--seeds 10] [--first-seed 100] [--duration-s 300]
        [--workdir /tmp/visrssi-drift] [--cores 2]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import yaml

from visrssi.core import config as visrssi_config
from visrssi.dataset.drift import session_table
from visrssi.dataset.settings import DriftSettings

REPO_ROOT = Path(__file__).resolve().parents[1]
SURVEYED = ["s01", "s02", "s03"]
DOOR = {"name": "closed door", "min": [3.4, 6.45], "max": [4.95, 6.55], "z": [0, 2.1], "material": "plaster"}
# scenario -> (its changed session, the twin.changes entry, the gateway it should flag or None)
SCENARIOS = {
    "unchanged": ("s04", None, None),
    "gw2 moved 1 m": ("s05", {"kind": "move_gateway", "gateway": "gw2", "by_m": [1.0, 0.0]}, "gw2"),
    "gw2 moved 2 m": ("s06", {"kind": "move_gateway", "gateway": "gw2", "by_m": [2.0, 0.0]}, "gw2"),
    "gw2 moved 3 m": ("s07", {"kind": "move_gateway", "gateway": "gw2", "by_m": [3.0, 0.0]}, "gw2"),
    "gw4 switched off": ("s08", {"kind": "gateway_off", "gateway": "gw4"}, "gw4"),
    "door closed": ("s09", {"kind": "add_box", "box": DOOR}, None),
}


def bench_config(seed: int, duration_s: float) -> dict:
    changes = [{"session": session, **change} for session, change, _ in SCENARIOS.values() if change]
    return {"source": "twin", "poses": {"source": "truth"},
            "twin": {"seed": seed, "sessions": 9, "duration_s": duration_s, "render": False, "changes": changes}}


def build(workdir: Path, seed: int, duration_s: float, cores: int) -> dict[str, Path]:
    """The filled tables of the seed's 9 sessions (built unless already there); their windows lie beside."""
    workdir.mkdir(parents=True, exist_ok=True)
    config = workdir / "bench.yaml"
    config.write_text(yaml.safe_dump(bench_config(seed, duration_s)))
    sessions = [f"s{k:02d}" for k in range(1, 10)]
    targets = {s: workdir / "results" / "filled" / f"{s}.parquet" for s in sessions}
    if not all(path.is_file() for path in targets.values()):
        command = [sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "-d", str(workdir),
                   "--configfile", str(REPO_ROOT / "config.yaml"), str(config), "--cores", str(cores),
                   "--quiet", "all", "--", *(str(p.relative_to(workdir)) for p in targets.values())]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode:
            raise SystemExit(f"seed {seed}: the workflow failed (exit {done.returncode}):\n{done.stderr[-3000:]}")
    return targets


def outcome(flags: set[tuple[str, str]], session: str, gateway: str | None, changed: bool) -> str:
    if not changed:
        return "no flag" if not flags else "false flag"
    if gateway is not None:
        if flags == {(session, gateway)}:
            return "found"
    elif flags and all(s == session for s, _ in flags):
        return "found"
    if not flags:
        return "missed"
    return "found, and elsewhere" if any(s == session for s, _ in flags) else "flagged elsewhere"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=100)
    parser.add_argument("--duration-s", type=float, default=300.0)
    parser.add_argument("--workdir", type=Path, default=Path("/tmp/visrssi-drift"))
    parser.add_argument("--cores", type=int, default=2)
    args = parser.parse_args(argv)
    settings = DriftSettings.from_config(visrssi_config.load(REPO_ROOT / "config.yaml"))
    rows, started = [], time.monotonic()
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        workdir = args.workdir / f"seed{seed}"
        tables = {s: pd.read_parquet(p) for s, p in build(workdir, seed, args.duration_s, args.cores).items()}
        windows = {s: pd.read_parquet(workdir / "results" / "windows" / f"{s}.parquet") for s in tables}
        for name, (session, change, gateway) in SCENARIOS.items():
            chosen = [*SURVEYED, session]
            table, _ = session_table({s: tables[s] for s in chosen}, settings, {s: windows[s] for s in chosen})
            flags = {(r.session, r.gateway) for r in table.itertuples() if r.flag}
            mine = table[(table["session"] == session) & (table["gateway"] == (gateway or ""))]
            rows.append({"seed": seed, "scenario": name, "outcome": outcome(flags, session, gateway, change is not None),
                         "flags": " ".join(f"{s}/{g}" for s, g in sorted(flags)),
                         "shape_p": float(mine["shape_p"].iloc[0]) if len(mine) else float("nan")})
        print(f"seed {seed} done ({time.monotonic() - started:.0f} s)", file=sys.stderr, flush=True)
    results = pd.DataFrame(rows)
    print(results.to_string(index=False))
    summary = results.groupby("scenario", sort=False)["outcome"].value_counts().unstack(fill_value=0)
    summary.insert(0, "seeds", summary.sum(axis=1))
    good = summary.get("found", 0) + summary.get("no flag", 0)
    summary.insert(1, "share right", (good / summary["seeds"]).round(2))
    print(f"\nsignificance {settings.significance} (family-wise), cell {settings.cell_m} m, "
          f"{args.duration_s:g}-s sessions, seeds {args.first_seed}-{args.first_seed + args.seeds - 1}")
    print(summary.to_string())
    three = summary.loc["gw2 moved 3 m", "share right"]
    quiet = summary.loc["unchanged", "share right"]
    print(f"\ngoal: 3-m move found in its session and gateway only in >= 90% of seeds: {three:.0%} "
          f"({'met' if three >= 0.9 else 'NOT met'}); unchanged twins without a flag >= 90%: {quiet:.0%} "
          f"({'met' if quiet >= 0.9 else 'NOT met'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
