"""Spread of the chunked-against-single label agreement (tests/test_sfm_chunks.py) with the math
kernels and thread counts changed, and whether each mapping repeats to the byte.

On a built tiny-twin project (the test suite's `tiny_run`, or `snakemake --cores 2 all` with
tests/configs/tiny.yaml), each variant maps session s01 from the project's own database twice over
in a fresh process: once as the workflow does (the single model, mapper auto) and once with the
test's chunks (hierarchical), aligns both and compares the camera-centre labels, as the test does.
A variant is a set of environment variables (OpenBLAS's kernel choice, thread counts) or a
busy loop on one core beside it. It prints the median and 90th percentile of the distance between
the two labels of each image, and a digest of each model's poses: the same digest is the same
floats. Changing OPENBLAS_CORETYPE is an experiment only: never in tests or CI.

    .venv/bin/python benchmarks/sfm_chunk_spread.py PROJECT [--variants default OMP_NUM_THREADS=2 ...]

A variant is `default`, `load` (a busy loop on one core beside it) or NAME=VALUE[,NAME=VALUE].
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

VARIANTS = ["default", "default", "load", "OMP_NUM_THREADS=1,OPENBLAS_NUM_THREADS=1",
            "OMP_NUM_THREADS=2,OPENBLAS_NUM_THREADS=2", "OPENBLAS_CORETYPE=Haswell",
            "OPENBLAS_CORETYPE=Sandybridge", "OPENBLAS_CORETYPE=Nehalem"]
# The test's chunks: the tiny session's 60 keyframes in 3 overlapping chunks.
CHUNKS = {"sfm.mapper": "hierarchical", "sfm.chunk_images": 25, "sfm.chunk_overlap": 10}


def labels(project: Path, work: Path, settings: dict) -> tuple[pd.DataFrame, dict]:
    from visrssi.sfm import align, mapping, poses

    raw, sfm = project / "data/raw", project / "results/sfm/s01"
    report = mapping.reconstruct(sfm / "database.db", raw, sfm / "keyframes.parquet", raw / "reference/locations.txt",
                                 "s01", work / "sparse", work / "map.json", settings, 1)
    align.align(work / "sparse", raw / "reference/locations.txt", sfm / "keyframes.parquet", "s01",
                work / "aligned", work / "align.json", settings)
    return poses.sfm_poses(work / "aligned", sfm / "keyframes.parquet", "s01", settings), report


def digest(frame: pd.DataFrame) -> str:
    registered = frame.loc[frame["registered"], ["x", "y", "z"]].to_numpy(dtype=np.float64)
    return hashlib.sha256(registered.tobytes()).hexdigest()[:12]


def one(project: Path) -> dict:
    """Both mappings in this process, with the environment it was started with."""
    from visrssi.core import config
    from visrssi.sfm import audit

    cfg = config.load(project / "config.yaml")
    settings = {f"{section}.{key}": value for section in ("sfm", "align", "keyframes", "poses")
                for key, value in cfg[section].items()}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        started = time.perf_counter()
        single, single_report = labels(project, tmp / "single", settings)
        chunked, _ = labels(project, tmp / "chunked", dict(settings, **CHUNKS))
        seconds = time.perf_counter() - started
    both = chunked.merge(single, on="image", suffixes=("_chunked", "_single"))
    both = both.loc[both["registered_chunked"] & both["registered_single"]]
    apart = np.hypot(both["x_chunked"] - both["x_single"], both["y_chunked"] - both["y_single"])
    stored = pd.read_parquet(project / "results/poses/s01.parquet")
    # The single model against the twin's truth, as tests/test_sfm_workflow.py bounds it.
    truth = pd.read_parquet(project / "data/raw/truth/s01.parquet")
    errors = audit.error_table(single, truth, pd.read_parquet(project / "results/sfm/s01/keyframes.parquet"))
    error = audit.error_stats(errors["error_2d_m"])
    return {"median_mm": round(1000 * float(np.median(apart)), 3), "p90_mm": round(1000 * float(np.quantile(apart, 0.9)), 3),
            "common": len(both), "single_mapper": single_report["mapper"],
            "single_error_median_mm": round(1000 * error["median_m"], 2), "single_error_p95_mm": round(1000 * error["p95_m"], 2),
            "single": digest(single),
            "chunked": digest(chunked), "single_is_the_projects": digest(single) == digest(stored),
            "seconds": round(seconds, 1)}


def run_variant(project: Path, variant: str) -> dict:
    env = dict(os.environ)
    if variant not in ("default", "load"):
        env.update(pair.split("=", 1) for pair in variant.split(","))
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if variant == "load" else None
    try:
        done = subprocess.run([sys.executable, __file__, str(project), "--one"], env=env, capture_output=True,
                              text=True, timeout=1800)
    finally:
        if busy:
            busy.kill()
            busy.wait()
    if done.returncode != 0:
        return {"error": done.stderr[-1500:]}
    return json.loads(done.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("project", type=Path)
    parser.add_argument("--variants", nargs="+", default=VARIANTS)
    parser.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(one(args.project.resolve())))
        return
    print(f"load before: {os.getloadavg()[0]:.2f}", flush=True)
    for variant in args.variants:
        print(json.dumps({"variant": variant, **run_variant(args.project.resolve(), variant),
                          "load": round(os.getloadavg()[0], 2)}), flush=True)


if __name__ == "__main__":
    main()
