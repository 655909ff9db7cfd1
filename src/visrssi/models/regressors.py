"""Kolakowski 2021's fingerprint regressors (Sensors 21, 6270): Gaussian-process regression and a
random forest, from scikit-learn, on the same flattened fingerprints as KNN."""

from __future__ import annotations

import numpy as np

from visrssi.models.settings import GaussianProcessSettings, RandomForestSettings

SKLEARN_MODELS = ("gaussian_process", "random_forest")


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
    raise KeyError(f"'{name}' is not a scikit-learn model (known: {', '.join(SKLEARN_MODELS)})")


def training_subset(samples: int, limit: int) -> np.ndarray:
    """Indices of at most `limit` samples, evenly spread in time (a GP's cost grows with n^3)."""
    if samples <= limit:
        return np.arange(samples)
    return np.unique(np.linspace(0, samples - 1, limit).round().astype(int))
