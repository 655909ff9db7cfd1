"""One model job: fit on train (choosing k or the epoch on val), score on test, write the artifacts.

Artifacts per model folder: model.pt (everything needed to predict again), metrics.json (small,
DVC metrics, identical for the same config and seed), timing.json (machine-dependent seconds),
predictions.parquet (one row per test sample), rec.csv (DVC plot) and settings.json (the model's own
and the input settings, norm.json and site.json the model was trained with, for `visrssi locate`).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd
import torch

from visrssi.contract.site import load_site
from visrssi.dataset import normalize
from visrssi.models import folder as recorded
from visrssi.models import nets, search, seeds, tracking
from visrssi.models.evaluate import error_metrics, euclidean_errors, predictions_table, rec_curve
from visrssi.models.regressors import SKLEARN_MODELS, build_regressor, training_subset
from visrssi.models.job import ModelJob
from visrssi.models.seeds import SeedRun
from visrssi.models.settings import (GaussianProcessSettings, GeometricSettings, KNNSettings, ModelSettings,
                                     NetSettings, RandomForestSettings, TrainSettings)
from visrssi.models.tracking import TrackSettings
from visrssi.models.sequences import Windows, build_windows, gateway_columns, step_seconds, time_prefix
from visrssi.models.train import Localiser, TrainResult, fit, make_deterministic, predict
from visrssi.models.trilateration import GeometricLocaliser

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Splits:
    train: pd.DataFrame
    val: pd.DataFrame
    test: pd.DataFrame

    @classmethod
    def read(cls, train: Path | str, val: Path | str, test: Path | str, train_percent: float = 100) -> "Splits":
        tables = [pd.read_parquet(p) for p in (train, val, test)]
        if train_percent < 100:
            tables[0] = time_prefix(tables[0], train_percent)
        return cls(*tables)


@dataclass(frozen=True)
class Fitted:
    """What a model job produced before writing: the settings it trained with (a search's choice), each
    seed's val and test estimates (the first seed's model is the one saved) plus what goes in metrics.json."""

    settings: ModelSettings
    val: Windows
    test: Windows
    runs: list[SeedRun]
    details: dict  # deterministic: goes in metrics.json
    checkpoint: dict
    timing: dict  # machine-dependent: goes in timing.json

    @property
    def predicted(self) -> np.ndarray:
        return self.runs[0].test


def _windows(splits: Splits, window_s: float) -> tuple[Windows, Windows, Windows]:
    """The three splits' windows, all with the training table's time step."""
    step_s = step_seconds(splits.train)
    return tuple(build_windows(t, window_s, step_s) for t in (splits.train, splits.val, splits.test))


def _flat(windows: Windows) -> np.ndarray:
    return windows.features.reshape(len(windows), -1)


def fit_knn(splits: Splits, settings: KNNSettings) -> Fitted:
    # scipy.spatial takes most of a second to import, and the other model jobs never need it
    from visrssi.models.neighbours import KNNRegressor

    train, val, test = _windows(splits, settings.window_s)
    knn = KNNRegressor(_flat(train), train.labels, weights=settings.weights)
    val_errors = knn.choose_k(_flat(val), val.labels, settings.k_candidates)
    log.info("knn: validation mean error by k: %s; chose k=%d", val_errors, knn.k)
    checkpoint = {"k": knn.k, "weights": knn.weights, "fingerprints": torch.tensor(_flat(train)),
                  "positions": torch.tensor(train.labels)}
    details = {"k": knn.k, "val_mean_m": round(val_errors[knn.k], 4), "train_samples": len(train)}
    runs = [SeedRun(None, knn.predict(_flat(val)), knn.predict(_flat(test)))]
    return Fitted(settings, val, test, runs, details, checkpoint, {})


def fit_sklearn(name: str, splits: Splits, settings: GaussianProcessSettings | RandomForestSettings,
                training: TrainSettings) -> Fitted:
    """A scikit-learn regressor on the flattened fingerprints, once per seed (the GP is deterministic)."""
    train, val, test = _windows(splits, settings.window_s)
    # A GP costs n^3, so it fits on at most max_train_samples windows; the forest fits on all of them.
    limit = settings.max_train_samples if isinstance(settings, GaussianProcessSettings) else len(train)
    chosen = training_subset(len(train), limit)
    seeded = training.seed_list() if name == "random_forest" else [training.seed]
    runs, started = [], time.perf_counter()
    for seed in seeded:
        regressor = build_regressor(name, settings, seed).fit(_flat(train)[chosen], train.labels[chosen])
        runs.append(SeedRun(seed, regressor.predict(_flat(val)), regressor.predict(_flat(test))))
        if seed == training.seed:
            saved = regressor
    log.info("%s: fitted on %d of %d training windows", name, len(chosen), len(train))
    details = {"val_mean_m": round(float(euclidean_errors(runs[0].val, val.labels).mean()), 4),
               "train_samples": len(chosen)}
    return Fitted(settings, val, test, runs, details, {"estimator": saved},
                  {"train_seconds": round(time.perf_counter() - started, 3)})


def fit_geometric(splits: Splits, settings: GeometricSettings, site_path: Path | str,
                  norm_path: Path | str) -> Fitted:
    site = load_site(site_path)
    missing = [g.name for g in site.gateways if g.position is None]
    if missing:
        raise ValueError(f"{site_path}: gateways {missing} have no 'position'; the geometric baseline "
                         "needs every gateway's [x, y, z], or set models.geometric.enabled: false")
    norm = json.loads(Path(norm_path).read_text())
    localiser = GeometricLocaliser.from_settings(np.array([g.position for g in site.gateways]), settings)
    columns = gateway_columns(splits.train)
    # One row per sample (window of one step), in the same sample order as every other model.
    val, test = (build_windows(t, window_s=1, step_s=1) for t in (splits.val, splits.test))
    predicted_val, predicted_test = (localiser.predict(normalize.to_dbm(w.features[:, -1], columns, norm))
                                     for w in (val, test))
    details = {"val_mean_m": round(float(euclidean_errors(predicted_val, val.labels).mean()), 4)}
    return Fitted(settings, val, test, [SeedRun(None, predicted_val, predicted_test)], details,
                  {"gateway_xyz": torch.from_numpy(localiser.gateway_xyz)}, {})


def _train_neural(name: str, splits: Splits, settings: NetSettings, training: TrainSettings,
                  threads: int, rssi_std_db: np.ndarray | None) -> tuple[Localiser, TrainResult, Windows, Windows]:
    """One seeded training of model `name` on train, stopped and picked on val; never reads test."""
    step_s = step_seconds(splits.train)
    train, val = (build_windows(t, settings.window_s, step_s) for t in (splits.train, splits.val))
    make_deterministic(training.seed, threads)
    steps, gateways = train.features.shape[1:]
    net = nets.build_net(name, settings, steps, gateways)
    localiser = Localiser(net, train.labels.mean(axis=0), train.labels.std(axis=0) + 1e-6)
    result = fit(localiser, train, val, training, settings, step_s, desc=f"{name} seed {training.seed}",
                 rssi_std_db=rssi_std_db)
    log.info("%s seed %d: %s", name, training.seed, result.summary())
    return localiser, result, train, val


def fit_neural(name: str, splits: Splits, settings: NetSettings, training: TrainSettings,
               threads: int, rssi_std_db: np.ndarray | None = None) -> Fitted:
    """Train (after an Optuna search on val when train.search.enabled), then predict test."""
    selection = None
    if training.search["enabled"]:
        def candidate(chosen: NetSettings) -> tuple[float, tuple]:
            trained = _train_neural(name, splits, chosen, training, threads, rssi_std_db)
            return trained[1].best_val_error_m, trained

        selection = search.select(name, settings, training, candidate)
        settings = selection.settings
        first = selection.trained
    else:
        first = _train_neural(name, splits, settings, training, threads, rssi_std_db)
    localiser, result, train, val = first
    test = build_windows(splits.test, settings.window_s, step_seconds(splits.train))
    # Further seeds train the chosen settings again; the first seed's model is the one saved.
    trainings = [first] + [_train_neural(name, splits, settings, replace(training, seed=seed), threads, rssi_std_db)
                           for seed in training.seed_list()[1:]]
    runs = [SeedRun(seed, predict(t[0], val), predict(t[0], test)) for seed, t in zip(training.seed_list(), trainings)]
    checkpoint = {"steps": train.features.shape[1], "state_dict": localiser.state_dict(), "history": result.history}
    details = {"epochs": result.epochs, "best_epoch": result.best_epoch, "stopped_by": result.stopped_by,
               "val_mean_m": round(result.best_val_error_m, 4), "train_samples": len(train),
               "parameters": sum(p.numel() for p in localiser.net.parameters())}
    capped = [t[1].epochs for t in trainings if t[1].stopped_by == "time_budget"]
    if capped:
        log.warning("%s: the time budget (train.time_budget_s) stopped %d of the seeds' trainings; this result "
                    "depends on the machine's speed", name, len(capped))
    seconds = [t[1].seconds for t in trainings]
    timing = {"train_seconds": round(sum(seconds), 3), "seed_train_seconds": [round(x, 3) for x in seconds],
              "seconds_per_epoch": round(result.seconds / max(result.epochs, 1), 4)}
    if len(trainings) > 1:
        details["seed_epochs"] = [t[1].epochs for t in trainings]
        details["seed_stopped_by"] = [t[1].stopped_by for t in trainings]
    if selection is not None:
        details["search"] = selection.summary()
        timing["search_seconds"] = round(selection.seconds, 3)
    return Fitted(settings, val, test, runs, details, checkpoint, timing)


def evaluation_blocks(fitted: Fitted, track_settings: TrackSettings, walls: np.ndarray) -> tuple[dict, dict]:
    """metrics.json's `seeds`, `ensemble` and `tracked` blocks, and the tracker's checkpoint entry.

    `tracked` runs the map-aware filter over each seed's val and test estimates, its measurement sd
    fitted on that seed's val errors, so it compares with `seeds` seed by seed."""
    val_truth, test_truth = fitted.val.labels, fitted.test.labels
    seed_list = [r.seed for r in fitted.runs]
    blocks = {}
    if len(fitted.runs) > 1:
        blocks["seeds"] = seeds.summary(val_truth, test_truth, {"val": [r.val for r in fitted.runs],
                                                                "test": [r.test for r in fitted.runs]}, seed_list)
        val_mean, test_mean = seeds.ensemble(fitted.runs)
        blocks["ensemble"] = {"val_mean_m": round(float(euclidean_errors(val_mean, val_truth).mean()), 4),
                              "test": error_metrics(euclidean_errors(test_mean, test_truth))}
    sds = [tracking.measurement_sd(r.val, val_truth) for r in fitted.runs]
    tracked = {split: [tracking.track(getattr(fitted, split).keys, getattr(r, split), track_settings, walls, sd)
                       for r, sd in zip(fitted.runs, sds)] for split in ("val", "test")}
    blocks["tracked"] = seeds.summary(val_truth, test_truth, tracked, seed_list)
    blocks["tracked"]["measurement_sd_m"] = [round(float(v), 4) for v in sds[0]]
    return blocks, {"measurement_sd_m": sds[0].tolist(), "settings": dataclasses.asdict(track_settings)}


def main(job: ModelJob, dataset: Mapping[str, Path | str], outputs: Mapping[str, Path | str],
         threads: int = 1, train_percent: float = 100) -> dict:
    """Fit model `job.name` with its `models.<name>` settings and write outputs["model"], ["metrics"],
    ["timing"], ["predictions"], ["rec"], and ["settings"] with the job's input sections."""
    name, settings, training = job.name, job.model, job.training
    started = time.perf_counter()
    splits = Splits.read(dataset["train"], dataset["val"], dataset["test"], train_percent)
    if name == "knn":
        fitted = fit_knn(splits, settings)
    elif name == "geometric":
        fitted = fit_geometric(splits, settings, dataset["site"], dataset["norm"])
    elif name in SKLEARN_MODELS:
        fitted = fit_sklearn(name, splits, settings, training)
    else:
        norm = json.loads(Path(dataset["norm"]).read_text())
        rssi_std_db = np.array([norm["std"][c] for c in gateway_columns(splits.train)])
        fitted = fit_neural(name, splits, settings, training, threads, rssi_std_db)
    errors = euclidean_errors(fitted.predicted, fitted.test.labels)
    site = load_site(dataset["site"])
    walls = tracking.wall_segments(site.floor_plan.walls if site.floor_plan else ())
    blocks, tracker = evaluation_blocks(fitted, job.tracking, walls)
    metrics = {"model": name, "train_percent": train_percent, "test": error_metrics(errors), **fitted.details,
               **blocks}
    timing = {**fitted.timing, "job_seconds": round(time.perf_counter() - started, 3)}
    for path in outputs.values():
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    # fitted.settings are a search's choice where it ran, else the configured ones.
    torch.save({"model": name, "settings": dataclasses.asdict(fitted.settings),
                "gateways": gateway_columns(splits.train), "train_percent": train_percent, "tracker": tracker,
                **fitted.checkpoint}, outputs["model"])
    Path(outputs["metrics"]).write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    Path(outputs["timing"]).write_text(json.dumps(timing, indent=2, sort_keys=True) + "\n")
    predictions_table(fitted.test.keys, fitted.test.labels, fitted.predicted).to_parquet(
        outputs["predictions"], index=False)
    rec_curve(errors, job.evaluation.rec_step_m).to_csv(outputs["rec"], index=False)
    if "settings" in outputs:
        recorded.write(recorded.model_settings(name, fitted.settings, job.inputs, step_seconds(splits.train),
                                               dataset["norm"], dataset["site"]), outputs["settings"])
    log.info("%s: test %s", name, metrics["test"])
    return metrics


def load_localiser(path: Path | str) -> Localiser:
    """Rebuild a trained neural model from its model.pt, ready for `train.predict`."""
    checkpoint = torch.load(path, weights_only=False)
    name = checkpoint["model"]
    settings = recorded.read_model_settings(name, checkpoint["settings"], path)
    net = nets.build_net(name, settings, checkpoint["steps"], len(checkpoint["gateways"]))
    localiser = Localiser(net, np.zeros(2), np.ones(2))
    localiser.load_state_dict(checkpoint["state_dict"])
    return localiser
