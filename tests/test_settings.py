"""A step's settings come from exactly the config keys its rule selects, with the schema's defaults."""

import json
import subprocess
import sys
from dataclasses import FrozenInstanceError, asdict, dataclass, fields
from typing import ClassVar

import pytest

from visrssi.core import config
from visrssi.core.settings import StepSettings, config_key
from visrssi.dataset.settings import SplitSettings, WindowSettings
from visrssi.models.catalogue import MODELS
from visrssi.models.folder import ModelFolderError, read_model_settings
from visrssi.models.families import FAMILIES, settings_from_config
from visrssi.models.settings import RecurrentSettings
from visrssi.sfm.settings import AlignSettings, MapSettings, PoseSettings
from visrssi.testing.project import REPO_ROOT
from visrssi.twin.settings import TwinSessionSettings, TwinSiteSettings

DEFAULTS = config.validate({})


def test_fields_read_their_section_and_named_keys_from_a_rules_selection():
    selected = config.select(DEFAULTS, "window", "interpolate.max_gap_s")
    settings = WindowSettings.from_selected(selected)
    assert settings == WindowSettings(seconds=1, agg="mean", clock="collector", max_gap_s=10)
    assert WindowSettings.config_keys() == ["window.seconds", "window.agg", "window.clock",
                                            "interpolate.max_gap_s"]


def test_a_key_the_rule_does_not_select_is_an_error_not_a_default():
    with pytest.raises(KeyError, match="interpolate.max_gap_s.*settings"):
        WindowSettings.from_selected(config.select(DEFAULTS, "window"))


def test_settings_are_frozen_and_lists_become_tuples():
    settings = SplitSettings.from_config(config.validate({"split": {"fractions": [0.8, 0.1, 0.1]}}))
    assert settings.fractions == (0.8, 0.1, 0.1)
    with pytest.raises(FrozenInstanceError):
        settings.seed = 3


def test_the_twin_rules_keys_build_the_twin_settings():
    site = TwinSiteSettings.from_selected(
        config.select(DEFAULTS, "twin.seed", "twin.world", "twin.world_overrides", "twin.camera", "twin.degrade"))
    session = TwinSessionSettings.from_config(DEFAULTS)
    assert session.seed == site.seed == 7 and session.camera == site.camera
    assert "twin.sessions" not in TwinSessionSettings.config_keys()  # more sessions never change one


def test_top_level_sections_and_dotted_overrides():
    @dataclass(frozen=True)
    class Example(StepSettings):
        section: ClassVar[str | None] = None
        source: str
        seed: int = config_key("twin.seed")

    assert Example.from_config(DEFAULTS) == Example(source="twin", seed=7)


def test_one_class_can_serve_sections_of_one_shape():
    selected = config.select(DEFAULTS, *RecurrentSettings.config_keys("models.gru"))
    gru = RecurrentSettings.from_selected(selected, section="models.gru")
    lstm = RecurrentSettings.from_config(DEFAULTS, section="models.lstm")
    assert (gru.window_s, gru.hidden, lstm.window_s, lstm.hidden) == (15, 64, 20, 64)
    with pytest.raises(KeyError, match="models.lstm.window_s"):
        RecurrentSettings.from_selected(selected, section="models.lstm")


def test_each_models_class_reads_every_key_of_its_section_but_enabled():
    assert list(FAMILIES) == list(MODELS) and set(MODELS) == set(DEFAULTS["models"])
    for name, entry in FAMILIES.items():
        assert {f.name for f in fields(entry.settings)} == set(DEFAULTS["models"][name]) - {"enabled"}, name


def test_a_recorded_models_settings_read_back_the_same_and_a_missing_key_is_named(tmp_path):
    path = tmp_path / "settings.json"
    for name in MODELS:
        settings = settings_from_config(name, DEFAULTS)
        assert read_model_settings(name, json.loads(json.dumps(asdict(settings))), path) == settings, name
    older = asdict(settings_from_config("gru", DEFAULTS))
    del older["fc_hidden"]
    with pytest.raises(ModelFolderError, match=r"settings\.json: .*'gru' lack fc_hidden.*retrain"):
        read_model_settings("gru", older, path)


def test_a_nested_step_is_read_from_its_own_keys_and_listed_once():
    keys = MapSettings.config_keys()
    assert keys[-len(AlignSettings.config_keys()):] == AlignSettings.config_keys()
    settings = MapSettings.from_selected(config.select(DEFAULTS, *keys))
    assert settings.align == AlignSettings.from_config(DEFAULTS)
    with pytest.raises(KeyError, match="align.planar_prior"):
        MapSettings.from_selected(config.select(DEFAULTS, *keys[:-1]))
    # poses.max_gap_s is read by both the poses step and its trajectory labels: one key, one value
    assert PoseSettings.config_keys().count("poses.max_gap_s") == 1
    poses = PoseSettings.from_config(config.validate({"poses": {"max_gap_s": 2}}))
    assert poses.max_gap_s == poses.trajectory.max_gap_s == 2


def test_a_snakemake_start_imports_none_of_the_steps_libraries():
    # the rule files import settings classes only (docs/config.md): each of these costs a tenth of a
    # second to seconds at every start, and every plan `visrssi dvc-sync` makes for DVC. (numpy is
    # not among them: Snakemake's own config loader, yte, imports it.)
    probe = ("import sys; from pathlib import Path; from visrssi.provenance.dag import loaded_workflow\n"
             f"with loaded_workflow(Path({str(REPO_ROOT)!r})): pass\n"
             "print(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in "
             "{'pandas', 'pyarrow', 'scipy', 'filterpy', 'torch', 'sklearn', 'jsonschema'})))")
    # the first start may check the config against its schema (jsonschema); a start after it reads
    # the checked config back
    first, then = (subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
                   for _ in range(2))
    assert {m.split(".")[0] for m in first.stdout.split()} <= {"jsonschema"} and then.stdout.split() == []
