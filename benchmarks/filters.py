"""Filters benchmark: each RSSI filter against the twin's noise-free signal, its cost, and what it
does to every model's test error, on the twin and on the shared real recording (docs/filters.md).

1. Signal (twin): per filter variant, RMSE to the noise-free mean and to the shadowed mean, lag,
   error on approach (visrssi.report.filters) and the cost per reading, as a ratio to the causal
   moving average timed in turn with it (visrssi.testing.timing).
2. Models (twin, then real): the real workflow in one work folder per data source; for each
   `filter.method` (in its configured variant) only the filter and what follows it rerun, and each
   model's test error is printed as a ratio to the same model unfiltered.

The data are sized here (sessions, duration); the models' and stages' settings stay the
defaults of config.yaml. Usage:

    .venv/bin/python benchmarks/filters.py [--sessions 4] [--duration-s 300] [--models knn,mlp]
        [--real ../shared/data/kolakowski2021-calibration] [--signal-only] [--cores 2]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import yaml

from visrssi.contract.site import load_site
from visrssi.core import config as visrssi_config
from visrssi.dataset.filters import apply_filter
from visrssi.dataset.settings import METHODS, FilterComparisonSettings
from visrssi.models.catalogue import MODELS
from visrssi.report import filters as compare
from visrssi.testing.timing import fastest_per_call


REPO_ROOT = Path(__file__).resolve().parents[1]

COST_BASELINE = "moving_average (causal)"


def snakemake(workdir: Path, configs: list[Path], targets: list[str], cores: int) -> None:
    command = [sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "-d", str(workdir),
               "--configfile", str(REPO_ROOT / "config.yaml"), *map(str, configs), "--cores", str(cores),
               "--quiet", "rules", "progress", "host"]
    done = subprocess.run([*command, "--", *targets])
    if done.returncode:
        raise SystemExit(f"the workflow failed (exit {done.returncode}); logs under {workdir}/results/logs/")


def models_config(models: list[str]) -> dict:
    """Only `models` enabled; their settings stay the defaults."""
    return {name: {"enabled": name in models} for name in MODELS}


def signal_table(workdir: Path, sessions: list[str], settings: FilterComparisonSettings) -> pd.DataFrame:
    """Part 1: every variant against the noise-free signal, and its cost per reading."""
    site = load_site(workdir / "data/raw/site.json")
    readings = [compare.with_truth(pd.read_parquet(workdir / f"results/readings/{s}.parquet"),
                                   pd.read_parquet(workdir / f"data/raw/truth/rssi/{s}.parquet")) for s in sessions]
    rows = [compare.compare(r, settings, site.target_beacons)[0] for r in readings]
    table = compare.pooled(rows, [len(r) for r in readings])
    every = pd.concat(readings, ignore_index=True)
    steps = {compare.variant_name(v): (lambda v=v: apply_filter(every, v))
             for v in settings.variants() if v.method != "none"}
    seconds = fastest_per_call(3.0, rounds=3, **steps)
    table["us_per_reading"] = table["filter"].map(lambda n: seconds.get(n, float("nan")) / len(every) * 1e6)
    table["cost_vs_moving_average"] = table["us_per_reading"] / table.loc[
        table["filter"] == COST_BASELINE, "us_per_reading"].iloc[0]
    return table.round(3)


def model_ratios(workdir: Path, configs: list[Path], models: list[str], cores: int, methods: list[str],
                 csv: Path) -> pd.DataFrame:
    """Part 2: each model's test error per filter method, as a ratio to the same model unfiltered;
    `csv` is rewritten after each method, so a cut-short run keeps what it measured."""
    targets = [f"results/models/{m}/metrics.json" for m in models]
    errors, timings = {}, {}
    for method in methods:
        started = time.perf_counter()
        choice = workdir / "filter.yaml"  # the last config file wins: only filter.method changes
        choice.write_text(yaml.safe_dump({"filter": {"method": method}}))
        snakemake(workdir, [*configs, choice], targets, cores)
        timings[method] = time.perf_counter() - started
        errors[method] = {m: json.loads((workdir / f"results/models/{m}/metrics.json").read_text())["test"]["mean_m"]
                          for m in models}
        print(f"filter {method}: {errors[method]} ({timings[method]:.0f} s)", flush=True)
        table = pd.DataFrame(errors).T  # rows: methods, columns: models
        ratios = table / table.loc["none"]
        ratios.columns = [f"{m}_vs_none" for m in ratios.columns]
        out = pd.concat([table.add_suffix("_mean_m"), ratios], axis=1)
        out["mean_ratio"] = ratios.mean(axis=1)
        out = out.round(3).rename_axis("filter").reset_index()
        out.to_csv(csv, index=False)
    return out


def twin_run(args, models: list[str], settings: FilterComparisonSettings) -> None:
    workdir = args.workdir / "twin"
    workdir.mkdir(parents=True, exist_ok=True)
    bench = workdir / "bench.yaml"
    bench.write_text(yaml.safe_dump({
        "source": "twin", "raw_dir": "data/raw", "poses": {"source": "truth"},
        "twin": {"sessions": args.sessions, "duration_s": float(args.duration_s), "render": False},
        "models": models_config(models)}))
    sessions = [f"s{i + 1:02d}" for i in range(args.sessions)]
    snakemake(workdir, [bench], [f"results/readings/{s}.parquet" for s in sessions], args.cores)
    signal = signal_table(workdir, sessions, settings)
    print(f"\n## Twin, signal ({args.sessions} sessions x {args.duration_s:.0f} s; cost baseline "
          f"{COST_BASELINE}; the machine was shared)\n")
    print(signal.to_string(index=False), flush=True)
    signal.to_csv(args.workdir / "twin_signal.csv", index=False)
    if args.signal_only:
        return
    ratios = model_ratios(workdir, [bench], models, args.cores, args.methods, args.workdir / "twin_models.csv")
    print("\n## Twin, model test error per filter (ratio to unfiltered)\n")
    print(ratios.to_string(index=False))


def real_import_args(folder: Path) -> list[str]:
    """The Kolakowski (2021) calibration runs as docs/real-data.md imports them."""
    return ["--time", "ts", "--yaw", "heading", "--receivers", str(folder / "anchors.csv"),
            "--floor-plan", str(folder / "layout.csv"), "--split-gap-s", "60", "--session", "run",
            "--site", "kolakowski2021"]


def real_run(args, models: list[str]) -> None:
    """The shared real recording through `visrssi import-table` and trajectory poses."""
    workdir = args.workdir / "real"
    raw = workdir / "data" / "raw"
    if raw.exists():
        shutil.rmtree(raw)
    raw.mkdir(parents=True)
    subprocess.run([str(Path(sys.executable).parent / "visrssi"), "import-table", str(args.real / "calibration_df.csv"),
                    "--raw-dir", str(raw), *real_import_args(args.real)], check=True)
    bench = workdir / "bench.yaml"
    bench.write_text(yaml.safe_dump({"source": "recorded", "raw_dir": "data/raw",
                                     "poses": {"source": "trajectory"}, "models": models_config(models)}))
    ratios = model_ratios(workdir, [bench], models, args.cores, args.methods, args.workdir / "real_models.csv")
    print(f"\n## Real recording ({args.real.name}), model test error per filter (ratio to unfiltered)\n")
    print(ratios.to_string(index=False))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=4)
    parser.add_argument("--duration-s", type=float, default=300)
    parser.add_argument("--models", default=",".join(MODELS), help="comma-separated; default: all")
    parser.add_argument("--methods", default=",".join(METHODS), help="filter methods to train with")
    parser.add_argument("--real", type=Path, default=None, help="folder of the real recording (SOURCE.md)")
    parser.add_argument("--skip-twin", action="store_true")
    parser.add_argument("--signal-only", action="store_true", help="part 1 only: no models")
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--workdir", type=Path, default=REPO_ROOT / "benchmarks" / "out" / "filters")
    args = parser.parse_args(argv)
    args.methods = args.methods.split(",")
    if args.methods[0] != "none":
        args.methods = ["none", *[m for m in args.methods if m != "none"]]
    models = args.models.split(",")
    config = visrssi_config.load()
    started = time.perf_counter()
    if not args.skip_twin:
        twin_run(args, models, FilterComparisonSettings.from_config(config))
    if args.real:
        real_run(args, models)
    print(f"\nwall time {time.perf_counter() - started:.0f} s on --cores {args.cores}; load average "
          f"(1/5/15 min): {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
