"""The knn family's fit and predictor: KNN on the flattened fingerprints, k chosen on val."""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import torch

from visrssi.models.fitting import Fitted, Splits, flat, split_windows
from visrssi.models.neighbours import KNNRegressor
from visrssi.models.seeds import SeedRun
from visrssi.models.sequences import Windows
from visrssi.models.settings import KNNSettings, SeedSettings

log = logging.getLogger(__name__)


def fit(name: str, splits: Splits, settings: KNNSettings, training: SeedSettings,
        dataset: Mapping[str, Path | str], threads: int) -> Fitted:
    train, val, test = split_windows(splits, settings.window_s)
    knn = KNNRegressor(flat(train), train.labels, weights=settings.weights)
    val_errors = knn.choose_k(flat(val), val.labels, settings.k_candidates)
    log.info("knn: validation mean error by k: %s; chose k=%d", val_errors, knn.k)
    checkpoint = {"k": knn.k, "weights": knn.weights, "fingerprints": torch.tensor(flat(train)),
                  "positions": torch.tensor(train.labels)}
    details = {"k": knn.k, "val_mean_m": round(val_errors[knn.k], 4), "train_samples": len(train)}
    runs = [SeedRun(None, knn.predict(flat(val)), knn.predict(flat(test)))]
    return Fitted(settings, val, test, runs, details, checkpoint, {})


def predictor(name: str, checkpoint: dict, settings: KNNSettings, norm: dict) -> Callable[[Windows], np.ndarray]:
    knn = KNNRegressor(checkpoint["fingerprints"].numpy(), checkpoint["positions"].numpy(),
                       k=checkpoint["k"], weights=checkpoint["weights"])
    return lambda windows: knn.predict(flat(windows))
