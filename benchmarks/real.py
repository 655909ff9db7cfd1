"""Real-data benchmark: the whole pipeline on a real robot BLE recording, with the shipped defaults.

The recording is Kolakowski 2021 (Zenodo, doi 10.5281/zenodo.5457591, CC BY 4.0; M. Kolakowski,
Sensors 21 (2021) 6270): a robot with LiDAR-SLAM carried a BLE tag through a furnished flat heard
by 6 receivers. `visrssi import-table` turns its calibration table into raw sessions (one per run)
with trajectories, `poses.source: trajectory` labels the windows, and the workflow trains and
scores every model. Only the data, its description (the tag's height, for the pretraining's radio
fit) and the split are set here; every model and training setting is config.yaml's, unless
`--overlay` merges a config file over it for a comparison (the goals are the shipped config's).

The test split is one whole run that neither training nor selection sees: by default the last
calibration run; with `--test-table` a separate run (the dataset's robot test run), imported the
same way. The earlier runs are cut in time into train and val (`--val-fraction` of their rows). The
split fractions are computed from the windowed rows so that the cut falls on the run boundary.
Prints the model table with ratios to KNN, the goals, the hyperparameters each model ran with (and
a search's choice when train.search is on), epochs and times. Usage:

    .venv/bin/python benchmarks/real.py [--data DIR] [--test-table CSV] [--cores 2] [--overlay YAML]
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

from visrssi.core import config
from visrssi.models.families import NEURAL
from visrssi.models.search import searched_keys
from visrssi.report.tables import method_comparison, read_metrics

REPO_ROOT = Path(__file__).resolve().parents[1]

DATA = REPO_ROOT.parent / "shared" / "data" / "kolakowski2021-calibration"  # ../shared beside the project
SITE = "kolakowski2021"
# How the table maps to the raw contract (SOURCE.md): ns times, blank = not heard, runs split at
# pauses longer than a minute, the receivers' positions and the flat's walls.
IMPORT = ["--time", "ts", "--time-unit", "ns", "--yaw", "heading", "--split-gap-s", "60"]
TAG_HEIGHT_M = 1.3  # SOURCE.md: the robot carried the BLE tag at 1.3 m


def visrssi(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "visrssi.cli", *args], check=True)


def import_runs(data: Path, test_table: Path | None, raw: Path) -> tuple[list[str], list[str]]:
    """Raw sessions of the calibration runs (and the test run); returns (train/val, test) sessions."""
    common = [*IMPORT, "--raw-dir", str(raw), "--site", SITE, "--receivers", str(data / "anchors.csv"),
              "--floor-plan", str(data / "layout.csv")]
    visrssi("import-table", str(data / "calibration_df.csv"), *common, "--session", "calibration")
    runs = sorted(p.name for p in (raw / "sessions").iterdir())
    if test_table is None:
        return runs[:-1], runs[-1:]
    visrssi("import-table", str(test_table), *common, "--session", "test")
    return runs, sorted(set(p.name for p in (raw / "sessions").iterdir()) - set(runs))


def snakemake(workdir: Path, configs: list[Path], cores: int, targets: list[str]) -> None:
    command = [sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "-d", str(workdir),
               "--configfile", str(REPO_ROOT / "config.yaml"), *map(str, configs), "--cores", str(cores),
               "--quiet", "progress", "--", *targets]
    if subprocess.run(command).returncode:
        raise SystemExit(f"the workflow failed; logs under {workdir}/results/logs/")


def fractions(workdir: Path, learn: list[str], test: list[str], val_fraction: float) -> list[float]:
    """Split fractions that put exactly the test runs' windows in test (they come last in time)."""
    times = {s: pd.read_parquet(workdir / "results" / "filled" / f"{s}.parquet", columns=["t"])["t"]
             for s in learn + test}
    rows = {s: len(t) for s, t in times.items()}
    if max(times[s].max() for s in learn) > min(times[s].min() for s in test):
        raise SystemExit(f"the test runs {test} must come after the calibration runs in time "
                         "(the sequential split puts the latest rows in test)")
    total = sum(rows.values())
    test_share = sum(rows[s] for s in test) / total
    val_share = (1 - test_share) * val_fraction
    return [1 - test_share - val_share, val_share, test_share]


def model_rows(workdir: Path, settings: dict) -> list[str]:
    table = pd.read_csv(workdir / "results" / "report" / "models.csv")
    lines = ["| model | mean over seeds ± spread (m) | x KNN | settings (chosen by the search where marked *) | "
             "epochs | best epochs | stopped by | train s (all seeds) |", "|---|---|---|---|---|---|---|---|"]
    knn = float(table.loc[table["key"] == "knn", "seed_mean_m"].iloc[0])
    for key, mean, spread in zip(table["key"], table["seed_mean_m"], table["seed_spread_m"]):
        folder = workdir / "results" / "models" / key
        metrics = json.loads((folder / "metrics.json").read_text())
        timing = json.loads((folder / "timing.json").read_text())
        if key in NEURAL:
            chosen = metrics.get("search", {}).get("chosen", {})
            shown = {k: chosen.get(k, settings["models"][key][k]) for k in searched_keys(key)}
            described = ", ".join(f"{k} {v}{'*' if k in chosen else ''}" for k, v in shown.items())
        elif key == "knn":
            described = f"k {metrics['k']}"
        elif key == "geometric":
            described = settings["models"][key]["method"]
        else:
            described = ", ".join(f"{k} {v}" for k, v in settings["models"][key].items() if k != "enabled")
        seconds = timing.get("search_seconds", timing.get("train_seconds", timing["job_seconds"]))
        lines.append(f"| {key} | {mean:.3f} ± {spread:.3f} | {mean / knn:.3f} | {described} | "
                     f"{metrics.get('seed_epochs', metrics.get('epochs', '–'))} | "
                     f"{metrics.get('seed_best_epochs', metrics.get('best_epoch', '–'))} | "
                     f"{metrics.get('seed_stopped_by', metrics.get('stopped_by', '–'))} | {seconds} |")
    return lines


def goals(table: pd.DataFrame) -> list[tuple[str, bool, str]]:
    """The issue's goals on the means over seeds; a network beats KNN only by more than its spread."""
    mean = dict(zip(table["key"], table["seed_mean_m"]))
    spread = dict(zip(table["key"], table["seed_spread_m"]))
    knn = mean["knn"]
    learned = {k: v for k, v in mean.items() if k in NEURAL}
    best = min(learned, key=learned.get)
    return [
        ("every network beats KNN by more than its seed spread", all(knn - mean[k] > spread[k] for k in NEURAL),
         ", ".join(f"{k} {mean[k] / knn:.2f} x (± {spread[k] / knn:.2f})" for k in NEURAL)),
        ("per-gateway LSTMs <= 0.75 x KNN", mean["per_gateway_lstm"] <= 0.75 * knn,
         f"{mean['per_gateway_lstm'] / knn:.3f} x"),
        ("best model <= 0.70 x KNN", learned[best] <= 0.70 * knn, f"{best}: {learned[best] / knn:.3f} x"),
    ]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DATA, help="the recording's folder (SOURCE.md)")
    parser.add_argument("--test-table", type=Path, help="a separate run for the test split (same columns)")
    parser.add_argument("--val-fraction", type=float, default=0.18,
                        help="share of the calibration rows, the latest, that form val (default 0.18, as 0.15 / 0.85)")
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--overlay", type=Path, help="a config file merged over config.yaml (a comparison)")
    parser.add_argument("--workdir", type=Path, default=REPO_ROOT / "benchmarks" / "out" / "real")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    if args.workdir.exists():
        shutil.rmtree(args.workdir)  # a fresh import: import-table refuses to overwrite sessions
    raw = args.workdir / "data" / "raw"
    learn, test = import_runs(args.data, args.test_table, raw)
    base = {"source": "recorded", "raw_dir": "data/raw", "poses": {"source": "trajectory"},
            "pretrain": {"beacon_height_m": TAG_HEIGHT_M}}
    config_path = args.workdir / "bench.yaml"
    config_path.write_text(yaml.safe_dump(base))
    filled = [f"results/filled/{s}.parquet" for s in learn + test]
    overlay = [args.overlay.resolve()] if args.overlay else []
    snakemake(args.workdir, [config_path, *overlay], args.cores, filled)
    split = {"split": {"method": "sequential", "fractions": fractions(args.workdir, learn, test, args.val_fraction)}}
    config_path.write_text(yaml.safe_dump({**base, **split}))
    snakemake(args.workdir, [config_path, *overlay], args.cores, ["results/report/models.csv"])
    wall = time.perf_counter() - started
    report = json.loads((args.workdir / "results" / "dataset" / "split.json").read_text())
    tested = {session for session, _, _ in report["time_ranges"]["test"]}
    learned = {session for part in ("train", "val") for session, _, _ in report["time_ranges"][part]}
    if tested != set(test) or learned & tested:
        raise SystemExit(f"the split did not hold out {test} whole (test holds {sorted(tested)}); "
                         f"see {args.workdir}/results/dataset/split.json")
    settings = config.validate(config.merge(yaml.safe_load((REPO_ROOT / "config.yaml").read_text()),
                                            yaml.safe_load(args.overlay.read_text()) if args.overlay else {}))
    table = pd.read_csv(args.workdir / "results" / "report" / "models.csv")
    print(f"train/val: {', '.join(learn)}; test: {', '.join(test)}; split rows "
          f"{ {k: v for k, v in report.items() if k in ('rows', 'achieved', 'train_coverage')} }")
    print("\n".join(model_rows(args.workdir, settings)))
    print("\nVal and test mean error over the seeds, their ensemble and the map-aware tracker (m):\n")
    print(method_comparison(read_metrics(args.workdir / "results" / "models" / key / "metrics.json"
                                         for key in table["key"])))
    print()
    for goal, met, detail in goals(table):
        print(f"{'PASS' if met else 'MISS'}  {goal}: {detail}")
    search = settings["train"]["search"]
    print(f"\ntrain.search: {'on, ' + str(search['trials']) + ' trials per model' if search['enabled'] else 'off'}; "
          f"wall time, import to report: {wall:.0f} s on --cores {args.cores}; load average at the end "
          f"(1/5/15 min): {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
