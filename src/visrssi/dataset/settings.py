"""The dataset steps' settings: filter, window, interpolate, split, export, card, drift.

Apart from the steps' code, which needs pandas: the rule files import these at every Snakemake
start (docs/config.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from visrssi.core.settings import Block, StepSettings, block, config_key, lookup


SPLITS = ("train", "val", "test")
# Training rows within split.guard_s of a held-out row: kept and published, used by no model.
GUARD = "guard"
PARTS = SPLITS + (GUARD,)  # every row of the dataset is in one
# The filter's methods; those that exist only as a causal filter.
METHODS = ("none", "kalman", "moving_average", "fourier", "particle", "grey")
CAUSAL_ONLY = ("particle", "grey")


@dataclass(frozen=True)
class KalmanParams(Block):
    process_var_db2_per_s: float
    measurement_var_db2: float


@dataclass(frozen=True)
class MovingAverageParams(Block):
    window_s: float


@dataclass(frozen=True)
class FourierParams(Block):
    cutoff_hz: float
    order: int
    grid_hz: float


@dataclass(frozen=True)
class ParticleParams(Block):
    particles: int
    process_sd_db_per_sqrt_s: float
    measurement_sd_db: float
    seed: int


@dataclass(frozen=True)
class GreyParams(Block):
    readings: int
    offset_db: float


# Each method's block of parameters, `filter.<method>` (method none has none).
PARAMS = {"kalman": KalmanParams, "moving_average": MovingAverageParams, "fourier": FourierParams,
          "particle": ParticleParams, "grey": GreyParams}


MethodParams = KalmanParams | MovingAverageParams | FourierParams | ParticleParams | GreyParams


@dataclass(frozen=True)
class FilterSettings(StepSettings):
    """The chosen method, whether it reads only past and present readings, and its own block of
    parameters (`filter.<method>`). The rule selects only these keys, so that another method's
    parameters rerun nothing; method none reads no block (and passing readings through is causal)."""

    section: ClassVar[str] = "filter"
    method: str
    causal: bool
    params: MethodParams | None
    max_gap_s: float = config_key("interpolate.max_gap_s")

    @classmethod
    def config_keys(cls, section: str | None = None) -> list[str]:
        """Every key the step may read: the method, the gap, and each method's block."""
        return ["filter.method", "interpolate.max_gap_s", "filter.causal", *(f"filter.{method}" for method in PARAMS)]

    @classmethod
    def rule_keys(cls, config: Mapping[str, Any], wildcards: Mapping[str, str] | None = None) -> list[str]:
        """The keys the step reads under `config`'s method: method none reads no block and is causal."""
        method = lookup(config, "filter.method", cls.__name__)
        return ["filter.method", "interpolate.max_gap_s"] + (
            [] if method == "none" else ["filter.causal", f"filter.{method}"])

    @classmethod
    def from_selected(cls, selected: Mapping[str, Any], section: str | None = None) -> FilterSettings:
        value = lambda key: lookup(selected, key, cls.__name__)  # noqa: E731
        method, max_gap_s = value("filter.method"), value("interpolate.max_gap_s")
        if method == "none":
            return cls(method=method, causal=True, params=None, max_gap_s=max_gap_s)
        return cls(method=method, causal=bool(value("filter.causal")),
                   params=PARAMS[method].from_mapping(value(f"filter.{method}")), max_gap_s=max_gap_s)


@dataclass(frozen=True)
class FilterComparisonSettings(StepSettings):
    """Every method's parameters, but not `filter.method`: the comparison runs them all."""

    section: ClassVar[str] = "filter"
    causal: bool
    kalman: KalmanParams = block(KalmanParams)
    moving_average: MovingAverageParams = block(MovingAverageParams)
    fourier: FourierParams = block(FourierParams)
    particle: ParticleParams = block(ParticleParams)
    grey: GreyParams = block(GreyParams)
    max_gap_s: float = config_key("interpolate.max_gap_s")

    def variants(self) -> list[FilterSettings]:
        """Every method, in each variant it has (causal, and offline where there is one)."""
        out = []
        for method in METHODS:
            for causal in ((True,) if method == "none" or method in CAUSAL_ONLY else (True, False)):
                params = None if method == "none" else getattr(self, method)
                out.append(FilterSettings(method=method, causal=causal, params=params, max_gap_s=self.max_gap_s))
        return out


@dataclass(frozen=True)
class InterpolateSettings(StepSettings):
    section: ClassVar[str] = "interpolate"
    max_gap_s: float


@dataclass(frozen=True)
class SplitSettings(StepSettings):
    section: ClassVar[str] = "split"
    method: str
    fractions: tuple[float, float, float]
    block_s: float
    blocks: int
    guard_s: float
    seed: int
    tolerance: float
    bin_m: float

    def __post_init__(self):
        # The one check the schema cannot express.
        if abs(sum(self.fractions) - 1) > 1e-6:
            raise ValueError(f"split.fractions {list(self.fractions)} must sum to 1")
        object.__setattr__(self, "fractions", tuple(float(f) for f in self.fractions))


@dataclass(frozen=True)
class WindowSettings(StepSettings):
    section: ClassVar[str] = "window"
    seconds: float
    agg: str
    clock: str
    # Also bounds the image spacing a window's label may be interpolated over.
    max_gap_s: float = config_key("interpolate.max_gap_s")

    @property
    def ns(self) -> int:
        return int(round(self.seconds * 1e9))


@dataclass(frozen=True)
class ExportSettings(StepSettings):
    window_s: float = config_key("window.seconds")


@dataclass(frozen=True)
class CardSettings(StepSettings):
    source: str = config_key("source")
    poses_source: str = config_key("poses.source")
    window_s: float = config_key("window.seconds")
    cell_m: float = config_key("coverage.cell_m")
    drift_cell_m: float = config_key("drift.cell_m")
    significance: float = config_key("drift.significance")
    pseudonymised: bool = config_key("publish.pseudonymise_macs")
    rssi_min_dbm: float = config_key("parse.rssi_min_dbm")
    # the twin's radio, for the hardware section and the RSSI floor
    upload_interval_s: float = config_key("twin.radio.upload_interval_s")
    rssi_1m_dbm: float = config_key("twin.radio.rssi_1m_dbm")
    rssi_1m_spread_db: float = config_key("twin.radio.rssi_1m_spread_db")
    tx_power_spread_db: float = config_key("twin.radio.tx_power_spread_db")
    sensitivity_dbm: float = config_key("twin.radio.sensitivity_dbm")


@dataclass(frozen=True)
class DriftSettings(StepSettings):
    section: ClassVar[str] = "drift"
    cell_m: float
    min_cells: int
    significance: float
    trend_degree: int
