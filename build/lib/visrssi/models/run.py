"""One model job: fit on train (choosing k or the epoch on val), score on test, write the artifacts.

Artifacts per model folder: model.pt (everything needed to predict again), metrics.json (small,
DVC metrics, identical for the same config and seed), timing.json (machine-dependent seconds),
predictions.parquet (one row per test sample) and rec.csv (DVC plot).
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd
import torch

from visrssi.models import registry
from visrssi.models.evaluate import error_metrics, euclidean_errors, predictions_table, rec_curve
from visrssi.models.trilateration import GeometricLocaliser
from visrssi.models.sequences import Windows, build_windows, gateway_columns, step_seconds, time_prefix
from visrssi.models.train import Localiser, TrainSettings, fit, make_deterministic, predict
from visrssi.site import load_site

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
    """What a model job produced before writing: test predictions plus what goes in metrics.json."""

    test: Windows
    predicted: np.ndarray
    details: dict  # deterministic: goes in metrics.json
    checkpoint: dict
    timing: dict  # machine-dependent: goes in timing.json


def _windows(splits: Splits, window_s: float) -> tuple[Windows, Windows, Windows]:
    """The three splits' windows, all with the training table's time step."""
    step_s = step_seconds(splits.train)
    return tuple(build_windows(t, window_s, step_s) for t in (splits.train, splits.val, splits.test))


def _flat(windows: Windows) -> np.ndarray:
    return windows.features.reshape(len(windows), -1)


def fit_knn(splits: Splits, settings: Mapping[str, Any]) -> Fitted:
    # scipy.spatial takes most of a second to import, and the other model jobs never need it
    from visrssi.models.neighbours import KNNRegressor

    train, val, test = _windows(splits, settings["window_s"])
    knn = KNNRegressor(_flat(train), train.labels, weights=settings["weights"])
    val_errors = knn.choose_k(_flat(val), val.labels, settings["k_candidates"])
    log.info("knn: validation mean error by k: %s; chose k=%d", val_errors, knn.k)
    checkpoint = {"k": knn.k, "weights": knn.weights, "fingerprints": torch.tensor(_flat(train)),
                  "positions": torch.tensor(train.labels)}
    details = {"k": knn.k, "val_mean_m": round(val_errors[knn.k], 4), "train_samples": len(train)}
    return Fitted(test, knn.predict(_flat(test)), details, checkpoint, {})


def _rssi_dbm(zscores: np.ndarray, columns: list[str], norm: Mapping[str, Any]) -> np.ndarray:
    """Undo the z-score of the RSSI columns with the training statistics in norm.json."""
    mean = np.array([norm["mean"][c] for c in columns])
    std = np.array([norm["std"][c] for c in columns])
    return zscores.astype(np.float64) * std + mean


def fit_geometric(splits: Splits, settings: Mapping[str, Any], site_path: Path | str,
                  norm_path: Path | str) -> Fitted:
    site = load_site(site_path)
    missing = [g.name for g in site.gateways if g.position is None]
    if missing:
        raise ValueError(f"{site_path}: gateways {missing} have no 'position'; the geometric baseline "
                         "needs every gateway's [x, y, z], or set models.geometric.enabled: false")
    norm = json.loads(Path(norm_path).read_text())
    localiser = GeometricLocaliser(
        np.array([g.position for g in site.gateways]), settings["rssi_at_1m_dbm"],
        settings["path_loss_exponent"], settings["beacon_height_m"], settings["method"])
    columns = gateway_columns(splits.train)
    # One row per sample (window of one step), in the same sample order as every other model.
    val, test = (build_windows(t, window_s=1, step_s=1) for t in (splits.val, splits.test))
    predicted_val, predicted_test = (localiser.predict(_rssi_dbm(w.features[:, -1], columns, norm))
                                     for w in (val, test))
    details = {"val_mean_m": round(float(euclidean_errors(predicted_val, val.labels).mean()), 4)}
    return Fitted(test, predicted_test, details, {"gateway_xyz": torch.from_numpy(localiser.gateway_xyz)}, {})


def fit_neural(name: str, splits: Splits, settings: Mapping[str, Any], train_settings: TrainSettings,
               threads: int) -> Fitted:
    train, val, test = _windows(splits, settings["window_s"])
    make_deterministic(train_settings.seed, threads)
    steps, gateways = train.features.shape[1:]
    net = registry.build_net(name, settings, steps, gateways)
    localiser = Localiser(net, train.labels.mean(axis=0), train.labels.std(axis=0) + 1e-6)
    result = fit(localiser, train, val, train_settings, desc=name)
    log.info("%s: %s", name, result.summary())
    checkpoint = {"steps": steps, "state_dict": localiser.state_dict(),
                  "history": result.history}
    details = {"epochs": result.epochs, "best_epoch": result.best_epoch, "stopped_by": result.stopped_by,
               "val_mean_m": round(result.best_val_error_m, 4), "train_samples": len(train),
               "parameters": sum(p.numel() for p in net.parameters())}
    timing = {"train_seconds": round(result.seconds, 3),
              "seconds_per_epoch": round(result.seconds / max(result.epochs, 1), 4)}
    return Fitted(test, predict(localiser, test), details, checkpoint, timing)


def train_and_evaluate(name: str, settings: Mapping[str, Any], train_config: Mapping[str, Any],
                       rec_step_m: float, dataset: Mapping[str, Path | str],
                       outputs: Mapping[str, Path | str], threads: int = 1, train_percent: float = 100) -> dict:
    """Fit model `name` and write outputs["model"], ["metrics"], ["timing"], ["predictions"], ["rec"]."""
    started = time.perf_counter()
    splits = Splits.read(dataset["train"], dataset["val"], dataset["test"], train_percent)
    if name == "knn":
        fitted = fit_knn(splits, settings)
    elif name == "geometric":
        fitted = fit_geometric(splits, settings, dataset["site"], dataset["norm"])
    else:
        fitted = fit_neural(name, splits, settings, TrainSettings.from_config(train_config, settings), threads)
    errors = euclidean_errors(fitted.predicted, fitted.test.labels)
    metrics = {"model": name, "train_percent": train_percent, "test": error_metrics(errors), **fitted.details}
    timing = {**fitted.timing, "job_seconds": round(time.perf_counter() - started, 3)}
    for path in outputs.values():
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    torch.save({"model": name, "settings": dict(settings), "gateways": gateway_columns(splits.train),
                "train_percent": train_percent, **fitted.checkpoint}, outputs["model"])
    Path(outputs["metrics"]).write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    Path(outputs["timing"]).write_text(json.dumps(timing, indent=2, sort_keys=True) + "\n")
    predictions_table(fitted.test.keys, fitted.test.labels, fitted.predicted).to_parquet(
        outputs["predictions"], index=False)
    rec_curve(errors, rec_step_m).to_csv(outputs["rec"], index=False)
    log.info("%s: test %s", name, metrics["test"])
    return metrics


def load_localiser(path: Path | str) -> Localiser:
    """Rebuild a trained neural model from its model.pt, ready for `train.predict`."""
    checkpoint = torch.load(path, weights_only=False)
    name = checkpoint["model"]
    net = registry.build_net(name, checkpoint["settings"], checkpoint["steps"], len(checkpoint["gateways"]))
    localiser = Localiser(net, np.zeros(2), np.ones(2))
    localiser.load_state_dict(checkpoint["state_dict"])
    return localiser
