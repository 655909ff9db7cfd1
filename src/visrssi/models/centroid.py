"""The centroid family's fit and predictor: every window placed at the mean of the training labels.

It learns nothing from the radio, so it is the floor every model must clear: a model that does not
beat it on val has not learned from the fingerprints (the model table says so per model)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import torch

from visrssi.models.evaluate import euclidean_errors
from visrssi.models.fitting import Fitted, Splits
from visrssi.models.seeds import SeedRun
from visrssi.models.sequences import Windows, build_windows
from visrssi.models.settings import CentroidSettings, SeedSettings


def _constant(centre: np.ndarray, count: int) -> np.ndarray:
    return np.repeat(centre[None, :].astype(np.float32), count, axis=0)


def fit(name: str, splits: Splits, settings: CentroidSettings, training: SeedSettings,
        dataset: Mapping[str, Path | str], threads: int) -> Fitted:
    centre = splits.train[["x", "y"]].to_numpy(np.float64).mean(axis=0)
    # One row per sample, in the same sample order as every other model.
    val, test = (build_windows(t, window_s=1, step_s=1) for t in (splits.val, splits.test))
    predicted_val, predicted_test = _constant(centre, len(val)), _constant(centre, len(test))
    details = {"val_mean_m": round(float(euclidean_errors(predicted_val, val.labels).mean()), 4),
               "centre": [round(float(v), 4) for v in centre], "train_samples": len(splits.train)}
    return Fitted(settings, val, test, [SeedRun(None, predicted_val, predicted_test)], details,
                  {"centre": torch.from_numpy(centre)}, {})


def predictor(name: str, checkpoint: dict, settings: CentroidSettings, norm: dict) -> Callable[[Windows], np.ndarray]:
    centre = checkpoint["centre"].numpy()
    return lambda windows: _constant(centre, len(windows))
