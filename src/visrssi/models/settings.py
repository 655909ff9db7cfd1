"""The settings of a model job, without importing torch (the rule files ask these classes for their keys).

Each model's own, `models.<name>`: one class per family of models with the same keys (the registry,
models/families.py, names each model's),

    family(name).settings.from_selected(snakemake.params.settings, section=model_section(name))

(`enabled` is no field: it decides whether the job exists, not what the model does); and the
training's, `train`, which every network shares (`TrainSettings`; the other models read its seeds only,
`SeedSettings`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from visrssi.core.settings import Block, StepSettings, block, config_key, nested
from visrssi.pretrain.settings import PretrainTrainSettings


@dataclass(frozen=True)
class KNNSettings(StepSettings):
    window_s: float
    k_candidates: tuple[int, ...]
    weights: str


@dataclass(frozen=True)
class NetSettings(StepSettings):
    """What every network has: its window and Adam's learning rate and L2 penalty."""

    window_s: float
    lr: float
    weight_decay: float


@dataclass(frozen=True)
class MLPSettings(NetSettings):
    hidden: int
    fc_layers: int


@dataclass(frozen=True)
class RecurrentSettings(NetSettings):
    """The RNN, GRU, LSTM and their bidirectional forms."""

    hidden: int
    layers: int
    fc_layers: int
    fc_hidden: int


@dataclass(frozen=True)
class PerGatewayLSTMSettings(NetSettings):
    hidden: int
    fc_layers: int
    fc_hidden: int


@dataclass(frozen=True)
class TransformerSettings(NetSettings):
    d_model: int
    heads: int
    layers: int
    feedforward: int
    dropout: float
    fc_layers: int
    fc_hidden: int


@dataclass(frozen=True)
class GeometricSettings(StepSettings):
    """The log-distance baseline; it ranges from the latest step alone, so it has no window."""

    method: str
    rssi_at_1m_dbm: float
    path_loss_exponent: float
    beacon_height_m: float


@dataclass(frozen=True)
class CentroidSettings(StepSettings):
    """The training labels' mean for every window: nothing to set, one step per sample."""


@dataclass(frozen=True)
class GaussianProcessSettings(StepSettings):
    window_s: float
    length_scale: float
    max_train_samples: int


@dataclass(frozen=True)
class RandomForestSettings(StepSettings):
    window_s: float
    trees: int
    min_samples_leaf: int
    max_features: float


ModelSettings = (KNNSettings | NetSettings | GeometricSettings | CentroidSettings | GaussianProcessSettings
                 | RandomForestSettings)

def model_section(name: str) -> str:
    """The config section of model `name`, which its class reads (`config_keys(model_section(name))`)."""
    return f"models.{name}"


@dataclass(frozen=True)
class AugmentSettings(Block):
    """`train.augment`: each perturbation's size, 0 for off."""

    receiver_dropout: float  # chance that one sample loses one receiver's whole window (set to its mean)
    rssi_jitter_db: float  # std of Gaussian noise added to every RSSI cell, in dB
    time_shift_s: float  # the window lags its label by 0..this many seconds (uniform)


@dataclass(frozen=True)
class SearchSettings(Block):
    """`train.search`: the Optuna search on val (models/search.py)."""

    enabled: bool
    trials: int
    time_cap_s: float


@dataclass(frozen=True)
class Augment:
    """Per-batch perturbations of the z-scored windows (all off at 0), the shift in steps of the table."""

    receiver_dropout: float
    rssi_jitter_db: float
    time_shift_steps: int

    @property
    def active(self) -> bool:
        return bool(self.receiver_dropout or self.rssi_jitter_db or self.time_shift_steps)


@dataclass(frozen=True)
class SeedSettings(StepSettings):
    """The training seeds, all of the `train` section that a model without gradient descent reads
    (the random forest fits once per seed, the Gaussian process with the first): so a network-only
    setting does not rerun it."""

    section: ClassVar[str] = "train"
    seed: int
    seeds: int

    def seed_list(self) -> list[int]:
        """The seeds each model trains with: `seed` and the `seeds - 1` after it."""
        return list(range(self.seed, self.seed + self.seeds))


@dataclass(frozen=True)
class TrainSettings(SeedSettings):
    """The `train` section, which the networks read; each model's own `lr` and `weight_decay` are in
    its `models` entry."""

    max_epochs: int
    time_budget_s: float
    batch_size: int
    lr_halve_every: int
    patience: int
    val_smoothing: float
    augment: AugmentSettings = block(AugmentSettings)
    search: SearchSettings = block(SearchSettings)
    pretrain: PretrainTrainSettings = nested(PretrainTrainSettings)

    def augmentation(self, step_s: float) -> Augment:
        """The augmentations, with the time shift in steps of the training table."""
        return Augment(self.augment.receiver_dropout, self.augment.rssi_jitter_db,
                       int(round(self.augment.time_shift_s / step_s)))


@dataclass(frozen=True)
class EvaluateSettings(StepSettings):
    section: ClassVar[str] = "evaluate"
    rec_step_m: float


@dataclass(frozen=True)
class TrackSettings(StepSettings):
    section: ClassVar[str] = "track"
    enabled: bool
    particles: int
    motion_sd_m_per_sqrt_s: float
    seed: int
    max_speed_m_s: float = config_key("align.max_speed_m_s")
