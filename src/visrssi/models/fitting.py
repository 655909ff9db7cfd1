"""What every model family's fit takes and gives: the three splits, and the fitted model's estimates,
checkpoint and details (models/families.py names each family's fit)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from visrssi.models.seeds import SeedRun
from visrssi.models.sequences import Windows, build_windows, segment_share, step_seconds
from visrssi.models.settings import ModelSettings


@dataclass(frozen=True)
class Splits:
    train: pd.DataFrame
    val: pd.DataFrame
    test: pd.DataFrame

    @classmethod
    def read(cls, train: Path | str, val: Path | str, test: Path | str, train_percent: float = 100,
             seed: int = 0) -> "Splits":
        """The three tables; below 100 %, train is a seeded share of its segments (the ablation)."""
        tables = [pd.read_parquet(p) for p in (train, val, test)]
        if train_percent < 100:
            tables[0] = segment_share(tables[0], train_percent, seed)
        return cls(*tables)


@dataclass(frozen=True)
class Fitted:
    """What a model job produced before writing: the settings it trained with (a search's choice), each
    seed's val and test estimates (the first seed's model is the one saved) plus what goes in metrics.json."""

    settings: ModelSettings
    val: Windows
    test: Windows
    runs: list[SeedRun]
    details: dict  # deterministic: goes in metrics.json
    checkpoint: dict
    timing: dict  # machine-dependent: goes in timing.json

    @property
    def predicted(self) -> np.ndarray:
        return self.runs[0].test


def split_windows(splits: Splits, window_s: float) -> tuple[Windows, Windows, Windows]:
    """The three splits' windows, all with the training table's time step."""
    step_s = step_seconds(splits.train)
    return tuple(build_windows(t, window_s, step_s) for t in (splits.train, splits.val, splits.test))


def flat(windows: Windows) -> np.ndarray:
    """Each window as one fingerprint row (steps x gateways values)."""
    return windows.features.reshape(len(windows), -1)
