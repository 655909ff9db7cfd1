"""Accuracy benchmark: the model table at paper-like scale on the twin (radio only, truth poses).

Runs the real workflow in its own work folder with 14 sessions of 10 min (the issue asks for at
least 7; the networks are data-limited and 14 still fit the 30-min budget), `twin.render: false`,
`poses.source: truth` and the twin's patrol walk, then prints the model table, the ablation and
each goal as a ratio to the KNN baseline of the same run. It changes only the data: every model and
training setting is config.yaml's. Usage:

    .venv/bin/python benchmarks/accuracy.py [--sessions 14] [--duration-s 600] [--cores 2]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import yaml

from visrssi.models.families import NEURAL
from visrssi.report.tables import method_comparison, read_metrics

REPO_ROOT = Path(__file__).resolve().parents[1]

TARGETS = ["results/report/models.csv", "results/report/ablation.csv"]


# The patrol walk: a survey robot drives a repeated loop between a few stops and pauses, so the
# history tells where on a known route it is; the exploring default never repeats a route, which
# left every sequence model near KNN (docs/twin.md, "The patrol walk").
ROBOT = {"walk": "patrol"}


def bench_config(sessions: int, duration_s: float) -> dict:
    return {"source": "twin", "raw_dir": "data/raw",
            "twin": {"sessions": sessions, "duration_s": float(duration_s), "render": False, "robot": ROBOT},
            "poses": {"source": "truth"}}


def goals(table: pd.DataFrame) -> list[tuple[str, bool, str]]:
    """The goals on the means over seeds."""
    mean = dict(zip(table["key"], table["seed_mean_m"]))
    knn = mean["knn"]
    learned = {k: v for k, v in mean.items() if k in NEURAL}
    best = min(learned, key=learned.get)
    recurrent = ["rnn", "gru", "lstm", "bigru", "bilstm", "per_gateway_lstm"]
    return [
        ("per-gateway LSTM <= 0.55 x KNN", mean["per_gateway_lstm"] <= 0.55 * knn,
         f"{mean['per_gateway_lstm'] / knn:.3f} x"),
        ("best model <= 0.50 x KNN", learned[best] <= 0.50 * knn, f"{best}: {learned[best] / knn:.3f} x"),
        ("every recurrent model beats the MLP", all(mean[k] < mean["mlp"] for k in recurrent),
         ", ".join(f"{k} {mean[k]:.2f}" for k in recurrent) + f" vs MLP {mean['mlp']:.2f}"),
        ("MLP beats KNN", mean["mlp"] < knn, f"{mean['mlp']:.2f} vs {knn:.2f} m"),
    ]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=14)
    parser.add_argument("--duration-s", type=float, default=600)
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--workdir", type=Path, default=REPO_ROOT / "benchmarks" / "out" / "accuracy")
    args = parser.parse_args(argv)
    args.workdir.mkdir(parents=True, exist_ok=True)
    config_path = args.workdir / "bench.yaml"
    config_path.write_text(yaml.safe_dump(bench_config(args.sessions, args.duration_s)))
    started = time.perf_counter()
    command = [sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "-d", str(args.workdir),
               "--configfile", str(REPO_ROOT / "config.yaml"), str(config_path), "--cores", str(args.cores),
               "--quiet", "progress", "--", *TARGETS]
    done = subprocess.run(command)
    wall = time.perf_counter() - started
    if done.returncode:
        print(f"the workflow failed (exit {done.returncode}); logs under {args.workdir}/results/logs/")
        return done.returncode
    report = args.workdir / "results" / "report"
    print((report / "models.md").read_text())
    print((report / "ablation.md").read_text())
    table = pd.read_csv(report / "models.csv")
    print("| model | epochs | stopped by | s/epoch | train s |\n|---|---|---|---|---|")
    for key in table["key"]:
        metrics = json.loads((args.workdir / "results" / "models" / key / "metrics.json").read_text())
        timing = json.loads((args.workdir / "results" / "models" / key / "timing.json").read_text())
        print(f"| {key} | {metrics.get('epochs', '–')} | {metrics.get('stopped_by', '–')} | "
              f"{timing.get('seconds_per_epoch', '–')} | {timing.get('train_seconds', timing['job_seconds'])} |")
    print("\nVal and test mean error over the seeds, their ensemble and the map-aware tracker (m):\n")
    print(method_comparison(read_metrics(args.workdir / "results" / "models" / key / "metrics.json"
                                         for key in table["key"])))
    print()
    for goal, met, detail in goals(table):
        print(f"{'PASS' if met else 'MISS'}  {goal}: {detail}")
    print(f"\nwall time, twin to report: {wall:.0f} s on --cores {args.cores} "
          f"({args.sessions} sessions x {args.duration_s:.0f} s; goal <= 1800 s); "
          f"load average at the end (1/5/15 min): {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
