"""Pretraining on a twin of the recorded site, on a "real" twin whose radio differs from the fitted one.

The "recording" is simulated, so its truth is known and nobody tuned against it: the twin world
of a recorded site.json (the Kolakowski 2021 flat of benchmarks/real.py, imported the same way;
CC BY 4.0, Zenodo doi 10.5281/zenodo.5457591) walked by the twin's robot and heard through the
twin's own radio, drawn from config.yaml's `twin.radio` with `--real-seed`: its path-loss exponents,
COST-231 walls, Gudmundson shadowing, drift, channel offsets, the robot's body and Rician fading,
most of which the fit's model (pretrain/radio_fit.py) does not have; only the gateways' power at 1 m
is set to the recording's anchors' level (`--real-rssi-1m-dbm`). `--runs` runs of `--run-s`
seconds, as long as the recording's; the last is test, the earlier ones are cut in time into train
and val (the latest `--val-fraction` of their rows), as real.py cuts the recording.

On that split, with config.yaml's settings: the fit and sampling stages as the workflow runs them
(pretrain/radio_fit.py, pretrain/sample.py, on train only), then each network from scratch and
pretrained for each `--sources` pretraining source, and KNN; 3 seeds each (train.seeds). Prints the
test mean over seeds ± spread and x KNN. Usage:

    .venv/bin/python benchmarks/pretrain_twin.py [--models mlp lstm ...] [--sources path_loss gaussian_process]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import shutil
import sys
import time
from dataclasses import replace
from pathlib import Path

import pandas as pd
import yaml

from real import DATA, TAG_HEIGHT_M, import_runs
from visrssi.contract.site import load_site
from visrssi.core import config
from visrssi.dataset import normalize
from visrssi.dataset.contract import write_dataset_table
from visrssi.dataset.io import write_json
from visrssi.models import run
from visrssi.models.catalogue import MODEL_FILES
from visrssi.models.families import NEURAL
from visrssi.models.job import ModelJob
from visrssi.pretrain import radio_fit, sample
from visrssi.pretrain.settings import PretrainFitSettings, PretrainSampleSettings
from visrssi.pretrain.site_world import site_world
from visrssi.twin.radio import site_radio

REPO_ROOT = Path(__file__).resolve().parents[1]


def real_runs(site_json: Path, settings: PretrainSampleSettings, runs: int, run_s: float,
              real_seed: int, rssi_1m_dbm: float) -> list[pd.DataFrame]:
    """The "real" twin's runs: filled windows heard through the twin's own drawn radio."""
    recorded = load_site(site_json)
    world = site_world(recorded, settings.beacon_height_m, settings.advertising_interval_ms)
    radio = replace(settings.radio, rssi_1m_dbm=rssi_1m_dbm)
    drawn = site_radio(world, radio, real_seed)
    walks = replace(settings, seed=real_seed, walk_duration_s=run_s)
    tables = []
    for index in range(runs):
        table = sample.walk_windows(world, drawn, radio, recorded, walks, index)
        table["session"] = f"run-{index + 1}"
        tables.append(table)
    return tables


def split_tables(runs: list[pd.DataFrame], val_fraction: float) -> dict[str, pd.DataFrame]:
    """Train and val: the earlier runs cut in time; test: the last run. Segments unique per split."""
    learn = pd.concat(runs[:-1], ignore_index=True)
    cut = int(round(len(learn) * (1 - val_fraction)))
    parts = {"train": learn.iloc[:cut], "val": learn.iloc[cut:], "test": runs[-1]}
    out = {}
    for name, table in parts.items():
        table = table.reset_index(drop=True)
        table["segment"] = table.groupby(["session", "segment"], sort=False).ngroup()
        out[name] = table
    return out


def train_model(task: tuple) -> tuple[str, str, dict]:
    """One model job (a worker process): its metrics.json."""
    variant, name, settings, dataset, folder = task
    outputs = {key: str(Path(folder) / variant / name / file) for key, file in MODEL_FILES.items()}
    metrics = run.main(ModelJob.from_config(settings, name), dataset, outputs, threads=1)
    return variant, name, metrics


def over_seeds(metrics: dict) -> tuple[float, float]:
    seeded = metrics.get("seeds", {}).get("test")
    return (seeded["mean_m"], seeded["spread_m"]) if seeded else (metrics["test"]["mean_m"], 0.0)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DATA, help="the recording whose site.json the twin takes")
    parser.add_argument("--runs", type=int, default=4)
    parser.add_argument("--run-s", type=float, default=345.0, help="each run's length (the recording's 23 min / 4)")
    parser.add_argument("--val-fraction", type=float, default=0.18)
    parser.add_argument("--real-seed", type=int, default=1000, help="the 'real' radio's and walks' seed")
    parser.add_argument("--real-rssi-1m-dbm", type=float, default=-45.0,
                        help="the 'real' gateways' mean power at 1 m: the Kolakowski anchors' level (radio_fit.json "
                             "of the recording: -41 to -49 dBm), not the twin office's Minew gateways' -59")
    parser.add_argument("--models", nargs="+", default=NEURAL)
    parser.add_argument("--sources", nargs="+", default=["path_loss"], choices=["path_loss", "gaussian_process"])
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--workdir", type=Path, default=REPO_ROOT / "benchmarks" / "out" / "pretrain_twin")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    if args.workdir.exists():
        shutil.rmtree(args.workdir)
    raw = args.workdir / "raw"
    import_runs(args.data, None, raw)
    site_json = raw / "site.json"
    shipped = yaml.safe_load((REPO_ROOT / "config.yaml").read_text())
    settings = config.validate(config.merge(shipped, {"source": "recorded",
                                                      "pretrain": {"beacon_height_m": TAG_HEIGHT_M}}))
    tables = split_tables(real_runs(site_json, PretrainSampleSettings.from_config(settings), args.runs,
                                    args.run_s, args.real_seed, args.real_rssi_1m_dbm), args.val_fraction)
    norm = normalize.fit(tables["train"])
    dataset = {"norm": str(args.workdir / "norm.json"), "site": str(site_json)}
    write_json(norm, dataset["norm"])
    for name, table in tables.items():
        dataset[name] = str(args.workdir / f"{name}.parquet")
        write_dataset_table(normalize.apply(table, norm, name), dataset[name])
    write_dataset_table(tables["train"], args.workdir / "train_dbm.parquet")
    fit_paths = (str(args.workdir / "radio_fit.json"), str(args.workdir / "radio_map.parquet"))
    radio_fit.main(str(args.workdir / "train_dbm.parquet"), str(site_json), *fit_paths,
                   PretrainFitSettings.from_config(settings))
    tasks = [("scratch", "knn", settings, dataset, args.workdir)]
    tasks += [("scratch", name, settings, dataset, args.workdir) for name in args.models]
    for source in args.sources:
        sourced = config.merge(settings, {"pretrain": {"enabled": True, "source": source}})
        windows = str(args.workdir / f"pretrain_{source}.parquet")
        sample.main(str(site_json), *fit_paths, dataset["norm"], windows, PretrainSampleSettings.from_config(sourced))
        tasks += [(source, name, sourced, {**dataset, "pretrain": windows}, args.workdir) for name in args.models]
    with multiprocessing.get_context("fork").Pool(args.processes) as pool:
        results = pool.map(train_model, tasks, chunksize=1)
    table = {(variant, name): over_seeds(m) for variant, name, m in results}
    knn = table[("scratch", "knn")][0]
    sizes = {k: len(v) for k, v in tables.items()}
    print(f"'real' twin of {load_site(site_json).name}: {args.runs} runs of {args.run_s:.0f} s, radio seed "
          f"{args.real_seed}; windows {sizes}; KNN {knn:.3f} m\n")
    variants = ["scratch", *args.sources]
    print("| model | " + " | ".join(f"{v} (m) | x KNN" for v in variants) + " |")
    print("|---|" + "---|---|" * len(variants))
    for name in args.models:
        cells = [f"{table[(v, name)][0]:.3f} ± {table[(v, name)][1]:.3f} | {table[(v, name)][0] / knn:.3f}"
                 for v in variants]
        print(f"| {name} | " + " | ".join(cells) + " |")
    fit = json.loads(Path(fit_paths[0]).read_text())
    print("\nfitted radio per gateway (exponent, 1 m dBm, wall dB, shadowing sd, fading sd):",
          "; ".join(f"{g['name']}: {g['path_loss_exponent']:.2f}, {g['rssi_1m_dbm']:.1f}, {g['wall_loss_db']:.1f}, "
                    f"{g['shadowing_sd_db']:.1f}, {g['fading_sd_db']:.1f}" for g in fit["gateways"]))
    print(f"\nwall time {time.perf_counter() - started:.0f} s, {args.processes} processes; load average at the end "
          f"(1/5/15 min): {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
