"""Kolakowski 2021's fingerprint regressors (Sensors 21, 6270): Gaussian-process regression and a
random forest, from scikit-learn, on the same flattened fingerprints as KNN; the family's fit and predictor."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from visrssi.models.evaluate import euclidean_errors
from visrssi.models.fitting import Fitted, Splits, flat, split_windows
from visrssi.models.seeds import SeedRun
from visrssi.models.sequences import Windows
from visrssi.models.settings import GaussianProcessSettings, RandomForestSettings, SeedSettings

log = logging.getLogger(__name__)


def build_regressor(name: str, settings: GaussianProcessSettings | RandomForestSettings, seed: int):
    """An unfitted scikit-learn regressor of (x, y) for model `name`."""
    # scikit-learn takes a second to import, and only these two model jobs need it
    if name == "random_forest":
        from sklearn.ensemble import RandomForestRegressor

        return RandomForestRegressor(n_estimators=settings.trees, min_samples_leaf=settings.min_samples_leaf,
                                     max_features=settings.max_features, random_state=seed, n_jobs=1)
    if name == "gaussian_process":
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        # A smooth radio map plus per-reading noise; the scales are fitted by maximum likelihood.
        kernel = ConstantKernel(1.0) * RBF(length_scale=settings.length_scale) + WhiteKernel(noise_level=0.1)
        return GaussianProcessRegressor(kernel=kernel, normalize_y=True, random_state=seed)
    raise KeyError(f"'{name}' is not a scikit-learn model (known: gaussian_process, random_forest)")


def training_subset(samples: int, limit: int) -> np.ndarray:
    """Indices of at most `limit` samples, evenly spread in time (a GP's cost grows with n^3)."""
    if samples <= limit:
        return np.arange(samples)
    return np.unique(np.linspace(0, samples - 1, limit).round().astype(int))


def fit(name: str, splits: Splits, settings: GaussianProcessSettings | RandomForestSettings, training: SeedSettings,
        dataset: Mapping[str, Path | str], threads: int) -> Fitted:
    """The regressor on the flattened fingerprints, once per seed (the GP is deterministic)."""
    train, val, test = split_windows(splits, settings.window_s)
    # A GP costs n^3, so it fits on at most max_train_samples windows; the forest fits on all of them.
    limit = settings.max_train_samples if isinstance(settings, GaussianProcessSettings) else len(train)
    chosen = training_subset(len(train), limit)
    seeded = training.seed_list() if name == "random_forest" else [training.seed]
    runs, started = [], time.perf_counter()
    for seed in seeded:
        regressor = build_regressor(name, settings, seed).fit(flat(train)[chosen], train.labels[chosen])
        runs.append(SeedRun(seed, regressor.predict(flat(val)), regressor.predict(flat(test))))
        if seed == training.seed:
            saved = regressor
    log.info("%s: fitted on %d of %d training windows", name, len(chosen), len(train))
    details = {"val_mean_m": round(float(euclidean_errors(runs[0].val, val.labels).mean()), 4),
               "train_samples": len(chosen)}
    return Fitted(settings, val, test, runs, details, {"estimator": saved},
                  {"train_seconds": round(time.perf_counter() - started, 3)})


def predictor(name: str, checkpoint: dict, settings: GaussianProcessSettings | RandomForestSettings,
              norm: dict) -> Callable[[Windows], np.ndarray]:
    estimator = checkpoint["estimator"]
    return lambda windows: estimator.predict(flat(windows))
