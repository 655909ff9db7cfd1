"""Benchmark the dataset chain at paper scale: parse -> poses (truth) -> window -> interpolate ->
split -> normalise, on the twin's payloads (no rendering).

Paper scale is 7 sessions x 30 min, 5 gateways, 10 beacons (the default world), with
`poses.source: truth`. The raw data is generated once (not timed) under benchmarks/out/dataset/.
The chain then runs in a fresh process, per session in a pool of `--workers` processes, as
Snakemake would run the per-session jobs on 2 cores; split and normalise run after them. The same
pool first decodes every payload line and its body with bare `json.loads`: the limit that any
parser of these files must pay, measured in the same run on the same cores.

It prints the wall time of the chain (goal <= 10 s on 2 cores), the peak memory (the parent's and
the largest worker's RSS) and the throughput as a ratio to the JSON-decode limit.

    .venv/bin/python benchmarks/dataset.py [--sessions 7] [--minutes 30] [--workers 2]
                                           [--method sequential|bhattacharyya]
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from visrssi.dataset.contract import PARTS, SPLITS

OUT = Path(__file__).resolve().parent / "out" / "dataset"


def twin_config(sessions: int, minutes: float) -> dict:
    from visrssi.core import config

    return config.load(overrides={"twin": {"sessions": sessions, "duration_s": minutes * 60, "render": False},
                                  "poses": {"source": "truth"}})


def generate(raw: Path, sessions: int, minutes: float, workers: int) -> None:
    """The twin's raw data, reused when a previous run made the same size."""
    from visrssi.contract.sessions import twin_session_ids
    from visrssi.twin.settings import TwinSessionSettings
    from visrssi.twin.writer import write_session, write_site

    marker = raw / "benchmark.json"
    size = {"sessions": sessions, "minutes": minutes}
    if marker.is_file() and json.loads(marker.read_text()) == size:
        return
    shutil.rmtree(raw, ignore_errors=True)
    twin = TwinSessionSettings.from_config(twin_config(sessions, minutes))
    start = time.perf_counter()
    write_site(twin, raw)
    ids = twin_session_ids(sessions)
    with ProcessPoolExecutor(workers) as pool:
        list(pool.map(write_session, [twin] * len(ids), ids, [raw] * len(ids)))
    marker.write_text(json.dumps(size))
    print(f"generated {sessions} x {minutes:g} min of twin payloads in {time.perf_counter() - start:.1f} s "
          "(not part of the measure)")


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def decode_only(payloads: Path) -> tuple[int, int, float]:
    """Lines and body elements of one session, decoded with bare json.loads and thrown away."""
    lines = elements = 0
    with open(payloads, encoding="utf-8") as f:
        for line in f:
            lines += 1
            elements += len(json.loads(json.loads(line)["body"]))
    return lines, elements, peak_rss_mb()


def chain_session(raw: Path, work: Path, session: str, settings: dict) -> dict:
    """The per-session jobs, through the same functions and files as the workflow's rules."""
    from visrssi.dataset import interpolate, window
    from visrssi.parse import parse_session, write_result
    from visrssi.parse.settings import ParseSettings
    from visrssi.contract.poses import write_poses
    from visrssi.sfm.poses import truth_poses

    times = {}
    paths = {k: work / k / f"{session}.{ext}" for k, ext in
             (("readings", "parquet"), ("quarantine", "parquet"), ("images", "parquet"), ("report", "json"),
              ("poses", "parquet"), ("windows", "parquet"), ("filled", "parquet"), ("interpolate", "json"))}
    for path in paths.values():
        path.parent.mkdir(parents=True, exist_ok=True)
    folder = raw / "sessions" / session
    clock = time.perf_counter()
    result = parse_session(folder / "payloads.jsonl", folder / "session.json", raw / "site.json",
                           ParseSettings.from_config(settings), session=session)
    write_result(result, paths["readings"], paths["quarantine"], paths["images"], paths["report"])
    times["parse"] = time.perf_counter() - clock
    clock = time.perf_counter()
    write_poses(truth_poses(raw / "truth" / f"{session}.parquet", paths["images"]), paths["poses"])
    times["poses"] = time.perf_counter() - clock
    clock = time.perf_counter()
    window.main(paths["readings"], paths["poses"], raw / "site.json", paths["windows"], session,
                window.WindowSettings.from_config(settings))
    times["window"] = time.perf_counter() - clock
    clock = time.perf_counter()
    interpolate.main(paths["windows"], paths["filled"], paths["interpolate"],
                     interpolate.InterpolateSettings.from_config(settings))
    times["interpolate"] = time.perf_counter() - clock
    return {"times": times, "readings": len(result.readings), "peak_mb": peak_rss_mb()}


def measure(raw: Path, sessions: int, minutes: float, workers: int, method: str) -> None:
    from visrssi.dataset import normalize, split
    from visrssi.contract.sessions import twin_session_ids

    config = twin_config(sessions, minutes)
    config["split"]["method"] = method
    ids = twin_session_ids(sessions)
    work = OUT / "results"
    shutil.rmtree(work, ignore_errors=True)
    with ProcessPoolExecutor(workers) as pool:
        list(pool.map(abs, range(workers)))  # start the workers before timing
        clock = time.perf_counter()
        decoded = list(pool.map(decode_only, [raw / "sessions" / s / "payloads.jsonl" for s in ids]))
        json_s = time.perf_counter() - clock

        clock = time.perf_counter()
        per_session = list(pool.map(chain_session, [raw] * len(ids), [work] * len(ids), ids, [config] * len(ids)))
        sessions_s = time.perf_counter() - clock
        tail = time.perf_counter()
        split.main([work / "filled" / f"{s}.parquet" for s in ids],
                   {n: work / "split" / f"{n}.parquet" for n in PARTS},
                   work / "dataset" / "split.json", split.SplitSettings.from_config(config))
        split_s = time.perf_counter() - tail
        tail = time.perf_counter()
        normalize.main({n: work / "split" / f"{n}.parquet" for n in SPLITS},
                       {n: work / "normalized" / f"{n}.parquet" for n in SPLITS}, work / "normalized" / "norm.json")
        normalize_s = time.perf_counter() - tail
        chain_s = time.perf_counter() - clock

    lines = sum(d[0] for d in decoded)
    readings = sum(d[1] for d in decoded) - lines  # element 0 of each body is the gateway itself
    stages = {k: sum(r["times"][k] for r in per_session) for k in per_session[0]["times"]}
    report = json.loads((work / "dataset" / "split.json").read_text())
    rows = sum(report["rows"].values())
    print(f"scale: {sessions} sessions x {minutes:g} min, {lines} POSTs, {readings} readings "
          f"({sum(r['readings'] for r in per_session)} accepted), {rows} dataset rows; "
          f"{workers} workers, split.method {method}")
    print(f"JSON-decode limit (bare json.loads of every line and body): {json_s:.2f} s "
          f"= {readings / json_s / 1e6:.2f} M readings/s")
    print(f"chain parse -> normalise: {chain_s:.2f} s wall (goal <= 10 s) = {readings / chain_s / 1e6:.2f} M readings/s")
    print(f"  per-session jobs {sessions_s:.2f} s wall; summed over workers: "
          + ", ".join(f"{k} {v:.2f} s" for k, v in stages.items()))
    print(f"  split {split_s:.2f} s, normalise {normalize_s:.2f} s")
    print(f"throughput ratio to the JSON-decode limit: {json_s / chain_s:.2f} "
          f"(the chain takes {chain_s / json_s:.1f}x bare decoding)")
    print(f"peak memory: parent {peak_rss_mb():.0f} MB, largest worker "
          f"{max(r['peak_mb'] for r in per_session):.0f} MB")
    print("split: achieved " + ", ".join(f"{k} {v:.3f}" for k, v in report["achieved"].items())
          + "; Bhattacharyya coefficient " + ", ".join(f"{k} {v['coefficient']:.4f}"
                                                       for k, v in report["bhattacharyya"].items()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sessions", type=int, default=7)
    parser.add_argument("--minutes", type=float, default=30)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--method", choices=["sequential", "bhattacharyya"], default="sequential")
    parser.add_argument("--measure", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    raw = OUT / f"raw-{args.sessions}x{args.minutes:g}"
    if args.measure:
        measure(raw, args.sessions, args.minutes, args.workers, args.method)
        return
    generate(raw, args.sessions, args.minutes, args.workers)
    # A fresh process, so the peak memory is the chain's alone, not the generator's.
    subprocess.run([sys.executable, __file__, "--measure", *sys.argv[1:]], check=True)


if __name__ == "__main__":
    main()
