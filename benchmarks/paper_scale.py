"""Paper-scale benchmark: SfM labels at the original's session length and camera rate.

Runs the real workflow in its own work folders on the rendered twin (degradations on, 1 Hz
keyframes, defaults otherwise) and prints, per run: the wall time, the CPU seconds per stage (from
Snakemake's benchmark files), the peak RSS of any job, and per session the registered keyframe
fraction and the label error (median, p95, max) against the twin's truth.

1. `--scaling 300 900 1800`: one session at each length through SfM to its audit; prints the
   exponent of SfM CPU time (features, match, map, align) against keyframes (goal <= 1.1).
   With `--compare-mappers`, the longest of those sessions is also mapped whole by each of
   pycolmap's mappers (incremental, global) from the same database, each without the fallback, and
   aligned and audited the same way as the workflow's own chunks. With
   `--compare-loops` it is matched and mapped again without loop-closure pairs, and the label
   error of both is printed by the time since the robot last saw a reference image.
2. `--full`: 7 sessions x 30 min through the whole pipeline to the model table (goal <= 1 h).
3. `--full-rate`: one session at `twin.camera_hz: 5` (one image per POST): every image labelled,
   registered or interpolated, and the audit covering every image.

    .venv/bin/python benchmarks/paper_scale.py [--scaling 300 900 1800 [--compare-mappers] [--compare-loops]]
        [--full] [--full-rate]
        [--sessions 7] [--duration-s 1800] [--full-rate-duration-s 1800] [--cores 2]

Each run's work folder (benchmarks/out/paper_scale/<run>/) is kept, so a rerun only rebuilds
what changed. The 2 cores are usually shared: the exponent compares CPU seconds, which another
job's load inflates far less than wall time.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from visrssi.contract.poses import write_poses
from visrssi.core import config
from visrssi.sfm import align, audit, mapping, matching, poses
from visrssi.sfm.matching import verified_pairs
from visrssi.sfm.names import in_session, is_reference
from visrssi.sfm.settings import AlignSettings, MapSettings, MatchSettings, PoseSettings

REPO_ROOT = Path(__file__).resolve().parents[1]
OUT = REPO_ROOT / "benchmarks" / "out" / "paper_scale"
SFM_STAGES = ("features", "match", "map_chunk", "map", "align")
MODEL_TABLE = "results/report/models.csv"


def run_workflow(name: str, overrides: dict, targets: list[str], cores: int) -> tuple[Path, float]:
    """The workflow in OUT/<name> with `overrides` over config.yaml, to `targets`; its wall seconds."""
    workdir = OUT / name
    workdir.mkdir(parents=True, exist_ok=True)
    config_path = workdir / "bench.yaml"
    config_path.write_text(yaml.safe_dump({"raw_dir": "data/raw", **overrides}))
    command = [sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "-d", str(workdir),
               "--configfile", str(REPO_ROOT / "config.yaml"), str(config_path), "--cores", str(cores),
               "--quiet", "progress", "--", *targets]
    started = time.perf_counter()
    done = subprocess.run(command)
    wall = time.perf_counter() - started
    if done.returncode:
        raise SystemExit(f"{name}: the workflow failed (exit {done.returncode}); logs under {workdir}/results/logs/")
    return workdir, wall


def stage_table(workdir: Path) -> pd.DataFrame:
    """CPU seconds, wall seconds and peak RSS (MB) per rule, summed over its jobs (max for RSS)."""
    rows = []
    for tsv in sorted((workdir / "results" / "benchmarks").glob("*/*.tsv")):
        record = pd.read_csv(tsv, sep="\t").iloc[-1]
        rows.append({"stage": tsv.parent.name, "job": tsv.stem, "wall_s": float(record["s"]),
                     "cpu_s": float(record["cpu_time"]), "max_rss_mb": float(pd.to_numeric(record["max_rss"],
                                                                                          errors="coerce"))})
    table = pd.DataFrame(rows)
    return table.groupby("stage").agg(jobs=("job", "count"), wall_s=("wall_s", "sum"), cpu_s=("cpu_s", "sum"),
                                      max_rss_mb=("max_rss_mb", "max"))


def session_table(workdir: Path) -> pd.DataFrame:
    rows = []
    for path in sorted((workdir / "results" / "sfm").glob("*/audit.json")):
        audit = json.loads(path.read_text())
        mapping = json.loads((path.parent / "map.json").read_text())
        error = audit["error_2d"]
        rows.append({"session": audit["session"], "mapper": mapping["mapper"], "images": audit["images"],
                     "keyframes": audit["keyframes"], "registered": audit["registered_keyframe_fraction"],
                     "labelled": audit["labelled_fraction"], "median_mm": 1000 * error.get("median_m", np.nan),
                     "p95_mm": 1000 * error.get("p95_m", np.nan), "max_mm": 1000 * error.get("max_m", np.nan),
                     "goals": session_goals(audit)})
    return pd.DataFrame(rows)


def session_goals(audit: dict) -> str:
    error = audit["error_2d"]
    met = (audit["registered_keyframe_fraction"] >= 0.98 and error.get("median_m", np.inf) <= 0.05
           and error.get("p95_m", np.inf) <= 0.15 and error.get("max_m", np.inf) <= 0.5)
    return "met" if met else "MISSED"


def print_run(name: str, workdir: Path, wall: float) -> pd.DataFrame:
    stages = stage_table(workdir)
    print(f"\n## {name}: wall {wall:.0f} s, CPU {stages['cpu_s'].sum():.0f} s, "
          f"peak job RSS {stages['max_rss_mb'].max():.0f} MB, load (1/5/15 min) "
          f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    print(stages.round(1).to_string())
    sessions = session_table(workdir)
    if len(sessions):
        print(sessions.round(3).to_string(index=False))
    return stages


def twin(sessions: int, duration_s: float, camera_hz: float = 1.0) -> dict:
    return {"source": "twin", "twin": {"sessions": sessions, "duration_s": float(duration_s), "camera_hz": camera_hz}}


# The stages of the scaling table: a chunked session's mapping is its chunk jobs plus the merge.
SCALING_STAGES = {"features": ["features"], "match": ["match"], "map": ["map_chunk", "map"], "align": ["align"]}


def scaling(durations: list[float], cores: int) -> Path:
    """Each duration's session through SfM to its audit, then CPU seconds per keyframe per stage,
    each against the shortest session's, and the exponent of CPU time against keyframes."""
    keyframes, per_stage = [], []
    for duration in durations:
        name = f"scaling-{duration:.0f}s"
        workdir, wall = run_workflow(name, twin(1, duration), ["results/sfm/s01/audit.json"], cores)
        stages = print_run(name, workdir, wall)
        keyframes.append(json.loads((workdir / "results/sfm/s01/audit.json").read_text())["keyframes"])
        cpu = {stage: stages.reindex(rules)["cpu_s"].fillna(0).sum() for stage, rules in SCALING_STAGES.items()}
        per_stage.append({**cpu, "SfM in all": sum(cpu.values())})
    table = pd.DataFrame(per_stage, index=[f"{d:.0f} s ({k})" for d, k in zip(durations, keyframes)])
    per_keyframe = table.div(keyframes, axis=0)
    print("\nCPU s per keyframe (rows: session length and keyframes):")
    print(per_keyframe.round(3).to_string())
    print(f"\nEach against {table.index[0]}:")
    print(per_keyframe.div(per_keyframe.iloc[0]).round(2).to_string())
    if len(durations) > 1:
        exponents = {stage: np.polyfit(np.log(keyframes), np.log(table[stage].clip(lower=1e-9)), 1)[0]
                     for stage in table.columns}
        print("\nExponent of CPU time against keyframes: "
              + ", ".join(f"{stage} {value:.2f}" for stage, value in exponents.items())
              + f" (SfM in all: {'met' if exponents['SfM in all'] <= 1.1 else 'MISSED'}, goal <= 1.1)")
    return workdir


def run_config(workdir: Path) -> dict:
    """The config the workflow in `workdir` ran with."""
    return config.load(REPO_ROOT / "config.yaml", overrides=yaml.safe_load((workdir / "bench.yaml").read_text()))


def poses_and_audit(out: Path, sfm: Path, raw: Path, settings: PoseSettings) -> dict:
    """The poses and audit steps on the aligned model in `out`, as the workflow runs them."""
    write_poses(poses.sfm_poses(out / "aligned", sfm / "keyframes.parquet", "s01", settings, out / "sparse",
                                out / "map.json"), out / "poses.parquet")
    return audit.audit(out / "poses.parquet", pd.read_parquet(raw / "truth/s01.parquet"), sfm / "keyframes.parquet",
                       "s01", out / "audit.json", out / "audit.parquet")


def align_step(out: Path, sfm: Path, raw: Path, settings: AlignSettings) -> None:
    align.main(sparse_dir=out / "sparse", locations_path=raw / "reference/locations.txt",
               keyframes_path=sfm / "keyframes.parquet", session="s01", aligned_dir=out / "aligned",
               report_path=out / "align.json", settings=settings)


def map_and_align(database: Path, out: Path, sfm: Path, raw: Path, settings: MapSettings) -> None:
    mapping.main(database=database, image_root=raw, keyframes_path=sfm / "keyframes.parquet",
                 locations_path=raw / "reference/locations.txt", session="s01", sparse_dir=out / "sparse",
                 report_path=out / "map.json", settings=settings, num_threads=2)
    align_step(out, sfm, raw, settings.align)


def since_reference_s(database: Path, keyframes: pd.DataFrame) -> pd.Series:
    """Per keyframe image, seconds since the last keyframe with a verified match to a reference image."""
    seeing = set()
    for pair in verified_pairs(database)[1]:
        if any(is_reference(n) for n in pair):
            seeing.update(in_session("s01", n) for n in pair if not is_reference(n))
    table = keyframes.loc[keyframes["keyframe"]].sort_values("t")
    last = table["t"].where(table["image"].isin(seeing)).ffill()
    return pd.Series(((table["t"] - last) / 1e9).to_numpy(), index=table["image"])


def compare_loops(workdir: Path) -> None:
    """Label error with and without loop-closure pairs (sfm.loop_pairs: 0), by the time since the
    robot last saw a reference image."""
    cfg, sfm, raw = run_config(workdir), workdir / "results/sfm/s01", workdir / "data/raw"
    settings, map_settings = MatchSettings.from_config(cfg), MapSettings.from_config(cfg)
    keyframes = pd.read_parquet(sfm / "keyframes.parquet")
    bins = [0, 10, 30, 60, 120, np.inf]
    print("\n| loop closures | since a reference, s | keyframes | median mm | p95 mm | max mm |\n"
          "|---|---|---|---|---|---|")
    for label, loop_pairs in (("with", settings.loop_pairs), ("without", 0)):
        out = workdir / "loops" / label
        out.mkdir(parents=True, exist_ok=True)
        database = sfm / "database.db"
        if loop_pairs != settings.loop_pairs:
            database = out / "database.db"
            matching.main(features_db=sfm / "features.db", keyframes_path=sfm / "keyframes.parquet", session="s01",
                          database=database, pairs_path=out / "pairs.txt",
                          settings=replace(settings, loop_pairs=loop_pairs), num_threads=2)
            map_and_align(database, out, sfm, raw, map_settings)
            poses_and_audit(out, sfm, raw, PoseSettings.from_config(cfg))
            errors = pd.read_parquet(out / "audit.parquet")
        else:
            errors = pd.read_parquet(sfm / "audit.parquet")
        errors = errors.loc[errors["keyframe"].fillna(False).astype(bool)].set_index("image")
        since = since_reference_s(database, keyframes).reindex(errors.index)
        for low, high in zip(bins[:-1], bins[1:]):
            chosen_rows = errors.loc[(since >= low) & (since < high), "error_2d_m"].dropna()
            if len(chosen_rows):
                print(f"| {label} | {low:.0f}-{high:.0f} | {len(chosen_rows)} | {1000 * chosen_rows.median():.1f} | "
                      f"{1000 * chosen_rows.quantile(0.95):.1f} | {1000 * chosen_rows.max():.0f} |", flush=True)


def compare_mappers(workdir: Path, mappers: list[str]) -> None:
    """Each mapper on the session's own database, with the settings the workflow ran with."""
    cfg = run_config(workdir)
    sfm, raw = workdir / "results/sfm/s01", workdir / "data/raw"
    print(f"\n| mapper | map CPU s | wall s | keyframes registered | references | median mm | p95 mm | max mm |\n"
          "|---|---|---|---|---|---|---|---|")
    for mapper in mappers:
        out = workdir / "mappers" / mapper
        out.mkdir(parents=True, exist_ok=True)
        chosen = replace(MapSettings.from_config(cfg), mapper=mapper, fallback=False)
        wall, cpu = time.perf_counter(), time.process_time()
        report = mapping.main(database=sfm / "database.db", image_root=raw, keyframes_path=sfm / "keyframes.parquet",
                              locations_path=raw / "reference/locations.txt", session="s01",
                              sparse_dir=out / "sparse", report_path=out / "map.json", settings=chosen, num_threads=2)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        try:
            align_step(out, sfm, raw, chosen.align)
            summary = poses_and_audit(out, sfm, raw, PoseSettings.from_config(cfg))
            error = summary["error_2d"]
            labels = (f"{summary['registered_keyframe_fraction']:.3f} | {report['kept']['references']} | "
                      f"{1000 * error['median_m']:.1f} | {1000 * error['p95_m']:.1f} | {1000 * error['max_m']:.0f}")
        except align.AlignmentError as failure:
            labels = f"{report['kept']['keyframes'] / report['keyframes']:.3f} | {report['kept']['references']} | " \
                     f"does not align: {str(failure)[:80]} | | "
        print(f"| {mapper} | {cpu:.0f} | {wall:.0f} | {labels} |", flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scaling", type=float, nargs="*", default=[], metavar="SECONDS")
    parser.add_argument("--compare-mappers", nargs="*", default=None, metavar="MAPPER",
                        help="map the longest --scaling session whole with each (default: incremental global); "
                             "the workflow itself maps it in chunks")
    parser.add_argument("--compare-loops", action="store_true",
                        help="the longest --scaling session again without loop-closure pairs")
    parser.add_argument("--full", action="store_true", help="7 x 30 min to the model table")
    parser.add_argument("--full-rate", action="store_true", help="one session at 5 Hz")
    parser.add_argument("--sessions", type=int, default=7)
    parser.add_argument("--duration-s", type=float, default=1800)
    parser.add_argument("--full-rate-duration-s", type=float, default=1800)
    parser.add_argument("--cores", type=int, default=2)
    args = parser.parse_args(argv)
    if args.scaling:
        longest = scaling(sorted(args.scaling), args.cores)
        if args.compare_mappers is not None:
            compare_mappers(longest, args.compare_mappers or ["incremental", "global"])
        if args.compare_loops:
            compare_loops(longest)
    if args.full:
        name = f"full-{args.sessions}x{args.duration_s:.0f}s"
        workdir, wall = run_workflow(name, twin(args.sessions, args.duration_s), [MODEL_TABLE], args.cores)
        print_run(name, workdir, wall)
        print(f"\n{args.sessions} x {args.duration_s:.0f} s, raw payloads to the model table: {wall:.0f} s "
              f"({'met' if wall <= 3600 else 'MISSED'}: goal <= 3600 s on 2 cores)")
    if args.full_rate:
        name = f"full-rate-{args.full_rate_duration_s:.0f}s"
        workdir, wall = run_workflow(name, twin(1, args.full_rate_duration_s, camera_hz=5.0),
                                     ["results/sfm/s01/audit.json"], args.cores)
        print_run(name, workdir, wall)
        audit = json.loads((workdir / "results/sfm/s01/audit.json").read_text())
        by_source = {k: v["count"] for k, v in audit["error_2d_by_source"].items()}
        print(f"\n5 Hz: {audit['images']} images, labelled {audit['labelled_fraction']:.4f}, by source {by_source}")
    if not (args.scaling or args.full or args.full_rate):
        parser.error("nothing to run: give --scaling, --full and/or --full-rate")
    return 0


if __name__ == "__main__":
    sys.exit(main())
