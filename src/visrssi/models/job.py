"""What one model job reads: the model's own settings, training (all of `train` for a network, its seeds
for any other model), tracking and evaluation, and the input sections its settings.json records
(models/folder.py). The model rules select `ModelJob.rule_keys` and their script builds
`ModelJob.from_selected`; a job without a `model` wildcard (the ablation) trains `evaluate.ablation_model`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from visrssi.core.config import select
from visrssi.core.settings import lookup
from visrssi.models.folder import input_keys, inputs_from_rule
from visrssi.models.families import family
from visrssi.models.settings import EvaluateSettings, ModelSettings, SeedSettings, TrackSettings, model_section

ABLATION_MODEL = "evaluate.ablation_model"


@dataclass(frozen=True)
class ModelJob:
    name: str
    model: ModelSettings
    training: SeedSettings  # a TrainSettings for a network
    evaluation: EvaluateSettings
    tracking: TrackSettings
    inputs: dict  # the sections that shaped the input rows, nested as settings.json records them

    @staticmethod
    def _name(values: Mapping[str, Any], wildcards: Mapping[str, str] | None) -> str:
        return (wildcards or {}).get("model") or lookup(values, ABLATION_MODEL, "ModelJob")

    @classmethod
    def rule_keys(cls, config: Mapping[str, Any], wildcards: Mapping[str, str] | None = None) -> list[str]:
        name = cls._name(config, wildcards)
        # `enabled` is read by no settings class, but the job exists by it (and the centroid has no other key).
        keys = [f"{model_section(name)}.enabled", *family(name).settings.config_keys(model_section(name)),
                *family(name).training.config_keys(),
                *TrackSettings.config_keys(), *EvaluateSettings.config_keys(), *input_keys(config)]
        return list(dict.fromkeys(keys + ([] if (wildcards or {}).get("model") else [ABLATION_MODEL])))

    @classmethod
    def from_selected(cls, selected: Mapping[str, Any], wildcards: Mapping[str, str] | None = None) -> ModelJob:
        name = cls._name(selected, wildcards)
        return cls(name=name, model=family(name).settings.from_selected(selected, section=model_section(name)),
                   training=family(name).training.from_selected(selected),
                   evaluation=EvaluateSettings.from_selected(selected),
                   tracking=TrackSettings.from_selected(selected), inputs=inputs_from_rule(selected))

    @classmethod
    def from_config(cls, config: Mapping[str, Any], name: str) -> ModelJob:
        """Model `name`'s job from a whole validated config (tests, benchmarks)."""
        wildcards = {"model": name}
        return cls.from_selected(select(config, *cls.rule_keys(config, wildcards)), wildcards)
