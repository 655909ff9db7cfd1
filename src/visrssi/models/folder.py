"""A model folder's settings.json: every setting that shaped the model's input, recorded at training.

`visrssi locate` and the live positions replay a model from its own folder (model.pt + settings.json),
never from the current config.yaml, so a model trained under another config still locates right.
A model job's keys (models/job.py) include input_keys, which asks the filter step for the keys its
rule selects.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from visrssi.dataset.settings import FilterSettings
from visrssi.models.families import FAMILIES
from visrssi.models.settings import ModelSettings, model_section

# The config sections whose values shape a model's input rows; `filter` too where the pipeline has it.
INPUT_SETTINGS = ("parse", "window", "interpolate")
FORMAT = 1
FILE = "settings.json"


class ModelFolderError(ValueError):
    """A model folder cannot be replayed; the message names the file and what to do."""


def input_keys(config: Mapping[str, Any]) -> tuple[str, ...]:
    """The dotted config keys the train rule selects for settings.json: the input sections, and of
    the filter only its method and the chosen method's parameters, as the filter rule selects them."""
    return INPUT_SETTINGS + tuple(key for key in FilterSettings.rule_keys(config)
                                  if key.partition(".")[0] not in INPUT_SETTINGS)


def inputs_from_rule(settings: Mapping[str, Any]) -> dict:
    """The input sections of a rule's dotted settings: {"filter.method": m} -> {"filter": {"method": m}}."""
    inputs: dict = {}
    for key, value in settings.items():
        section, _, name = key.partition(".")
        if section not in INPUT_SETTINGS + ("filter",):
            continue
        if name:
            inputs.setdefault(section, {})[name] = value
        else:
            inputs[section] = value
    return inputs


def model_settings(name: str, model: ModelSettings, inputs: Mapping[str, Any], step_s: float,
                   norm_path: Path | str, site_path: Path | str) -> dict:
    """What settings.json holds: the model's and the input settings, the training time step, norm.json
    and site.json."""
    return {"format": FORMAT, "model": name, "model_settings": dataclasses.asdict(model),
            "inputs": {key: inputs[key] for key in sorted(inputs)}, "step_s": step_s,
            "norm": json.loads(Path(norm_path).read_text()), "site": json.loads(Path(site_path).read_text())}


def write(settings: dict, path: Path | str) -> None:
    Path(path).write_text(json.dumps(settings, indent=2, sort_keys=True, allow_nan=False) + "\n")


@dataclass(frozen=True)
class Recorded:
    """settings.json read back, checked enough that a missing piece fails here, not mid-run."""

    path: Path
    model: str
    model_settings: ModelSettings
    inputs: dict
    step_s: float
    norm: dict
    site: dict

    @property
    def window_s(self) -> float:
        """The model's own window (sequence length, seconds); one step for the baselines, which have none."""
        return getattr(self.model_settings, "window_s", self.step_s)


def read_model_settings(name: str, recorded: Mapping[str, Any], path: Path | str) -> ModelSettings:
    """Model `name`'s settings as a model file (`path`) recorded them, through the class the job built."""
    if name not in FAMILIES:
        raise ModelFolderError(f"{path}: unknown model '{name}'; this version knows {', '.join(FAMILIES)}")
    settings_class = FAMILIES[name].settings
    missing = [f.name for f in dataclasses.fields(settings_class) if f.name not in recorded]
    if missing:
        raise ModelFolderError(f"{path}: the settings of model '{name}' lack {', '.join(missing)}: an older version "
                               f"trained it; retrain it (snakemake --forcerun {Path(path).parent}/model.pt)")
    return settings_class.from_selected({model_section(name): recorded}, section=model_section(name))


def read(folder: Path | str) -> Recorded:
    if not Path(folder).is_dir():
        raise ModelFolderError(f"{folder}: no such model folder; give a trained one such as results/models/knn "
                               "(`snakemake --cores 2 all` trains them)")
    path = Path(folder) / FILE
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ModelFolderError(f"{path} not found: this model folder was trained before models recorded "
                               "their input settings; retrain it (snakemake results/models/<name>/settings.json)"
                               ) from None
    except json.JSONDecodeError as err:
        raise ModelFolderError(f"{path}: not valid JSON ({err}); retrain the model") from None
    if data.get("format") != FORMAT:
        raise ModelFolderError(f"{path}: format {data.get('format')!r}, this version reads {FORMAT}; retrain the model")
    missing = [k for k in INPUT_SETTINGS + ("filter",) if k not in data.get("inputs", {})]
    if missing:
        raise ModelFolderError(f"{path}: no recorded {', '.join(missing)} settings; retrain the model")
    return Recorded(path=path, model=data["model"],
                    model_settings=read_model_settings(data["model"], data["model_settings"], path),
                    inputs=data["inputs"], step_s=float(data["step_s"]), norm=data["norm"], site=data["site"])
