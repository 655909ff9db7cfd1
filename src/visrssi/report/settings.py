"""The report tables' settings.

Apart from the steps' code, which needs pandas: the rule files import these at every Snakemake
start (docs/config.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from visrssi.core.settings import StepSettings, config_key, lookup
from visrssi.models.families import family
from visrssi.models.settings import ModelSettings, model_section


@dataclass(frozen=True)
class ModelTableSettings(StepSettings):
    """Every model's settings (`models.<name>`, through its family's class), for its window."""

    models: Mapping[str, ModelSettings]

    @classmethod
    def from_selected(cls, selected: Mapping[str, Any], section: str | None = None) -> ModelTableSettings:
        names = lookup(selected, "models", cls.__name__)
        return cls(models={name: family(name).settings.from_selected(selected, section=model_section(name))
                           for name in names})


@dataclass(frozen=True)
class AblationSettings(StepSettings):
    model: str = config_key("evaluate.ablation_model")
