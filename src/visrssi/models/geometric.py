"""The geometric family's fit and predictor: log-distance trilateration (models/trilateration.py) from
site.json's gateway positions; nothing is trained, and each sample is the latest step alone."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import torch

from visrssi.contract.site import load_site
from visrssi.dataset import normalize
from visrssi.models.evaluate import euclidean_errors
from visrssi.models.fitting import Fitted, Splits
from visrssi.models.seeds import SeedRun
from visrssi.models.sequences import Windows, build_windows, gateway_columns
from visrssi.models.settings import GeometricSettings, SeedSettings
from visrssi.models.trilateration import GeometricLocaliser


def fit(name: str, splits: Splits, settings: GeometricSettings, training: SeedSettings,
        dataset: Mapping[str, Path | str], threads: int) -> Fitted:
    site_path = dataset["site"]
    site = load_site(site_path)
    missing = [g.name for g in site.gateways if g.position is None]
    if missing:
        raise ValueError(f"{site_path}: gateways {missing} have no 'position'; the geometric baseline "
                         "needs every gateway's [x, y, z], or set models.geometric.enabled: false")
    norm = json.loads(Path(dataset["norm"]).read_text())
    localiser = GeometricLocaliser.from_settings(np.array([g.position for g in site.gateways]), settings)
    columns = gateway_columns(splits.train)
    # One row per sample (window of one step), in the same sample order as every other model.
    val, test = (build_windows(t, window_s=1, step_s=1) for t in (splits.val, splits.test))
    predicted_val, predicted_test = (localiser.predict(normalize.to_dbm(w.features[:, -1], columns, norm))
                                     for w in (val, test))
    details = {"val_mean_m": round(float(euclidean_errors(predicted_val, val.labels).mean()), 4)}
    return Fitted(settings, val, test, [SeedRun(None, predicted_val, predicted_test)], details,
                  {"gateway_xyz": torch.from_numpy(localiser.gateway_xyz)}, {})


def predictor(name: str, checkpoint: dict, settings: GeometricSettings, norm: dict) -> Callable[[Windows], np.ndarray]:
    """`norm` (norm.json) undoes the z-score: the ranging reads dBm."""
    localiser = GeometricLocaliser.from_settings(checkpoint["gateway_xyz"].numpy(), settings)
    columns = list(norm["columns"])
    return lambda windows: localiser.predict(normalize.to_dbm(windows.features[:, -1], columns, norm))
