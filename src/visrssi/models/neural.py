"""The networks' fit and predictor: each seed trained by gradient descent on train, stopped and picked on
val (models/train.py), after an Optuna search where train.search.enabled (models/search.py)."""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from visrssi.models import nets, search
from visrssi.models.fitting import Fitted, Splits
from visrssi.models.seeds import SeedRun
from visrssi.models.sequences import Windows, build_windows, gateway_columns, step_seconds
from visrssi.models.settings import NetSettings, TrainSettings
from visrssi.models.train import Localiser, TrainResult, make_deterministic, predict
from visrssi.models.train import fit as fit_network

log = logging.getLogger(__name__)


def train_once(name: str, splits: Splits, settings: NetSettings, training: TrainSettings, threads: int,
               rssi_std_db: np.ndarray | None, pretrain: pd.DataFrame | None = None) -> Trained:
    """One seeded training of model `name` on train, stopped and picked on val; never reads test.

    With `pretrain` (the twin's windows, pretrain/sample.py), the network first trains on those,
    stopped by `pretrain.patience` on the same val, then goes on from there on train. Its label
    scaling is the recording's training labels' either way."""
    step_s = step_seconds(splits.train)
    train, val = (build_windows(t, settings.window_s, step_s) for t in (splits.train, splits.val))
    make_deterministic(training.seed, threads)
    steps, gateways = train.features.shape[1:]
    net = nets.build_net(name, settings, steps, gateways)
    localiser = Localiser(net, train.labels.mean(axis=0), train.labels.std(axis=0) + 1e-6)
    pretrained = None
    if pretrain is not None:
        twin = build_windows(pretrain, settings.window_s, step_s)
        pretraining = replace(training, max_epochs=training.pretrain.max_epochs, patience=training.pretrain.patience)
        pretrained = fit_network(localiser, twin, val, pretraining, settings, step_s,
                                 desc=f"{name} seed {training.seed} pretrain", rssi_std_db=rssi_std_db)
        log.info("%s seed %d pretrained on %d twin windows: %s", name, training.seed, len(twin),
                 pretrained.summary())
    result = fit_network(localiser, train, val, training, settings, step_s, desc=f"{name} seed {training.seed}",
                         rssi_std_db=rssi_std_db)
    log.info("%s seed %d: %s", name, training.seed, result.summary())
    return Trained(localiser, result, train, val, pretrained)


def fit(name: str, splits: Splits, settings: NetSettings, training: TrainSettings,
        dataset: Mapping[str, Path | str], threads: int) -> Fitted:
    """Train (after an Optuna search on val when train.search.enabled), then predict test; each
    training pretrains on dataset["pretrain"] (the twin's windows) where the DAG gives it."""
    norm = json.loads(Path(dataset["norm"]).read_text())
    rssi_std_db = np.array([norm["std"][c] for c in gateway_columns(splits.train)])
    pretrain = pd.read_parquet(dataset["pretrain"]) if dataset.get("pretrain") else None

    def trained_with(chosen: NetSettings, seeded: TrainSettings) -> Trained:
        return train_once(name, splits, chosen, seeded, threads, rssi_std_db, pretrain)

    selection = None
    if training.search.enabled:
        def candidate(chosen: NetSettings) -> tuple[float, Trained]:
            trained = trained_with(chosen, training)
            return trained.result.best_val_error_m, trained

        selection = search.select(name, settings, training, candidate)
        settings = selection.settings
        first = selection.trained
    else:
        first = trained_with(settings, training)
    localiser, result, train = first.localiser, first.result, first.train
    test = build_windows(splits.test, settings.window_s, step_seconds(splits.train))
    # Further seeds train the chosen settings again; the first seed's model is the one saved.
    trainings = [first] + [trained_with(settings, replace(training, seed=seed)) for seed in training.seed_list()[1:]]
    runs = [SeedRun(seed, predict(t.localiser, t.val), predict(t.localiser, test))
            for seed, t in zip(training.seed_list(), trainings)]
    checkpoint = {"steps": train.features.shape[1], "state_dict": localiser.state_dict(), "history": result.history}
    details = {"epochs": result.epochs, "best_epoch": result.best_epoch, "stopped_by": result.stopped_by,
               "val_mean_m": round(result.best_val_error_m, 4), "train_samples": len(train),
               "parameters": sum(p.numel() for p in localiser.net.parameters())}
    capped = [t.result.epochs for t in trainings if t.result.stopped_by == "time_budget"]
    if capped:
        log.warning("%s: the time budget (train.time_budget_s) stopped %d of the seeds' trainings; this result "
                    "depends on the machine's speed", name, len(capped))
    seconds = [t.result.seconds + (t.pretrained.seconds if t.pretrained else 0.0) for t in trainings]
    timing = {"train_seconds": round(sum(seconds), 3), "seed_train_seconds": [round(x, 3) for x in seconds],
              "seconds_per_epoch": round(result.seconds / max(result.epochs, 1), 4)}
    if len(trainings) > 1:
        details["seed_epochs"] = [t.result.epochs for t in trainings]
        details["seed_best_epochs"] = [t.result.best_epoch for t in trainings]
        details["seed_stopped_by"] = [t.result.stopped_by for t in trainings]
    if pretrain is not None:
        details["pretrain"] = {"windows": len(pretrain), "epochs": [t.pretrained.epochs for t in trainings],
                               "best_epochs": [t.pretrained.best_epoch for t in trainings],
                               "best_val_mean_m": [round(t.pretrained.best_val_error_m, 4) for t in trainings]}
    if selection is not None:
        details["search"] = selection.summary()
        timing["search_seconds"] = round(selection.seconds, 3)
    return Fitted(settings, first.val, test, runs, details, checkpoint, timing)


@dataclass(frozen=True)
class Trained:
    localiser: Localiser
    result: TrainResult
    train: Windows
    val: Windows
    pretrained: TrainResult | None  # the pretraining on the twin's windows, where it ran


@dataclass(frozen=True)
class NetworkPredictor:
    """A trained network's positions for windows; `localiser` is the torch module (ONNX export)."""

    localiser: Localiser

    def __call__(self, windows: Windows) -> np.ndarray:
        return predict(self.localiser, windows)


def predictor(name: str, checkpoint: dict, settings: NetSettings, norm: dict) -> NetworkPredictor:
    """The network of a model.pt (its `settings` are those it trained with: a search's choice where one ran)."""
    net = nets.build_net(name, settings, checkpoint["steps"], len(checkpoint["gateways"]))
    localiser = Localiser(net, np.zeros(2), np.ones(2))
    localiser.load_state_dict(checkpoint["state_dict"])
    return NetworkPredictor(localiser)
