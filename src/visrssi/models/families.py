"""The one registry of model families: for every model of the `models` section, its settings class,
its kind, and the module with its fit and predictor.

Training (models/run.py) fits through it, and the Optuna search runs inside its networks' fit
(models/neural.py); the locator (locate/model.py) rebuilds a predictor through it; the ONNX export
takes only its networks, and the report tells the networks apart by it. It imports no torch or
scikit-learn, so the rule files can read it at every Snakemake start: a family's code is imported
when it is first asked to fit or predict.

    family(name).settings                                               the class of `models.<name>`
    family(name).training                                               the class of what it reads of `train`
    family(name).fit(name, splits, settings, training, dataset, threads)   -> Fitted
    family(name).predictor(name, checkpoint, settings, norm)            -> windows -> (samples, 2) positions
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

from visrssi.models.settings import (CentroidSettings, GaussianProcessSettings, GeometricSettings, KNNSettings,
                                     MLPSettings, ModelSettings, PerGatewayLSTMSettings, RandomForestSettings,
                                     RecurrentSettings, SeedSettings, TrainSettings, TransformerSettings,
                                     model_section)

if TYPE_CHECKING:  # for the annotations only: numpy and pandas are not imported at Snakemake's start
    import numpy as np

    from visrssi.models.fitting import Fitted, Splits
    from visrssi.models.sequences import Windows

# The kinds: "neural", trained by gradient descent on the windows (train.*, the search, ONNX export);
# "fingerprint", fitted in closed form on the flattened windows; "geometric", ranged from the gateways'
# positions, with nothing trained; "baseline", the training labels' mean, which every model must beat.


def _knn() -> ModuleType:
    from visrssi.models import knn  # scipy.spatial: most of a second to import

    return knn


def _regressors() -> ModuleType:
    from visrssi.models import regressors

    return regressors


def _geometric() -> ModuleType:
    from visrssi.models import geometric

    return geometric


def _centroid() -> ModuleType:
    from visrssi.models import centroid

    return centroid


def _networks() -> ModuleType:
    from visrssi.models import neural  # torch

    return neural


@dataclass(frozen=True)
class Family:
    settings: type[ModelSettings]
    kind: str
    code: Callable[[], ModuleType]  # the module with fit(...) and predictor(...), imported on first use

    @property
    def training(self) -> type[SeedSettings]:
        """What the family reads of `train`: all of it (and `pretrain`) for a network, else the seeds."""
        return TrainSettings if self.kind == "neural" else SeedSettings

    def fit(self, name: str, splits: Splits, settings: ModelSettings, training: SeedSettings,
            dataset: Mapping[str, Path | str], threads: int) -> Fitted:
        """Fit on train (choosing on val), and estimate val and test; `dataset` names norm.json and site.json."""
        return self.code().fit(name, splits, settings, training, dataset, threads)

    def predictor(self, name: str, checkpoint: dict, settings: ModelSettings,
                  norm: dict) -> Callable[[Windows], np.ndarray]:
        """The fitted model of a model.pt, as a function of windows; `settings` are those it trained with."""
        return self.code().predictor(name, checkpoint, settings, norm)


FAMILIES: dict[str, Family] = {
    "knn": Family(KNNSettings, "fingerprint", _knn),
    "centroid": Family(CentroidSettings, "baseline", _centroid),
    "mlp": Family(MLPSettings, "neural", _networks),
    **dict.fromkeys(("rnn", "gru", "lstm", "bigru", "bilstm"), Family(RecurrentSettings, "neural", _networks)),
    "per_gateway_lstm": Family(PerGatewayLSTMSettings, "neural", _networks),
    "transformer": Family(TransformerSettings, "neural", _networks),
    "geometric": Family(GeometricSettings, "geometric", _geometric),
    "gaussian_process": Family(GaussianProcessSettings, "fingerprint", _regressors),
    "random_forest": Family(RandomForestSettings, "fingerprint", _regressors),
}
# The networks, in table order.
NEURAL = [name for name, f in FAMILIES.items() if f.kind == "neural"]


def family(name: str) -> Family:
    if name not in FAMILIES:
        raise KeyError(f"unknown model '{name}'; this version knows {', '.join(FAMILIES)}")
    return FAMILIES[name]


def settings_from_config(name: str, config: Mapping[str, Any]) -> ModelSettings:
    """Model `name`'s settings from a whole validated config (tests, benchmarks)."""
    return family(name).settings.from_config(config, section=model_section(name))
