"""The config schema: defaults filled, and every kind of mistake stopped with one clear line."""

import subprocess
import sys

import pytest
import yaml

from visrssi.core import config
from visrssi.testing.project import PROJECT_CONFIG, REPO_ROOT


def test_shipped_config_is_valid_and_defaults_fill_in():
    resolved = config.load(PROJECT_CONFIG)
    assert resolved["source"] == "twin"
    minimal = config.validate({})
    assert minimal["window"]["agg"] == "mean"
    assert minimal["split"]["fractions"] == [0.7, 0.15, 0.15]
    assert minimal["align"]["min_common_images"] == 3


def test_validate_does_not_modify_its_input():
    raw = {"twin": {"seed": 3}}
    config.validate(raw)
    assert raw == {"twin": {"seed": 3}}


@pytest.mark.parametrize("override, message", [
    ({"twin": {"sesions": 2}}, "config key 'twin.sesions' is not known"),
    ({"colour": "blue"}, "config key 'colour' is not known"),
    ({"twin": {"sessions": "two"}}, "config key 'twin.sessions': 'two' is not of type 'integer'"),
    ({"twin": {"sessions": 0}}, "config key 'twin.sessions': 0 is less than the minimum of 1"),
    ({"window": {"agg": "mode"}}, "config key 'window.agg': 'mode' is not one of"),
    ({"split": {"fractions": [0.5, 0.5]}}, "config key 'split.fractions'"),
    ({"source": "cloud"}, "config key 'source'"),
])
def test_mistakes_name_the_key(override, message):
    with pytest.raises(config.ConfigError) as err:
        config.validate(config.merge(config.load(PROJECT_CONFIG), override))
    text = str(err.value)
    assert message in text
    assert "\n" not in text


def test_select_returns_dotted_keys():
    resolved = config.load(PROJECT_CONFIG)
    picked = config.select(resolved, "twin.seed", "window")
    assert picked == {"twin.seed": resolved["twin"]["seed"], "window": resolved["window"]}


def test_snakemake_stops_before_any_job_on_a_bad_key(tmp_path):
    bad = yaml.safe_load(PROJECT_CONFIG.read_text())
    bad["window"]["seconds"] = -1
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(bad))
    run = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--configfile", str(path)],
                         cwd=REPO_ROOT, capture_output=True, text=True)
    assert run.returncode != 0
    output = run.stdout + run.stderr
    assert "config key 'window.seconds'" in output
    assert "Job stats" not in output


@pytest.mark.parametrize("override, message", [
    ({"twin": {"sessions": 2, "changes": [{"session": "s03", "kind": "gateway_off", "gateway": "gw2"}]}},
     "twin.changes entry 0 (gateway_off) names session 's03', which this build does not have (its sessions: s01, s02)"),
    ({"twin": {"sessions": 2, "changes": [{"session": "s01", "kind": "move_gateway", "gateway": "gw1", "by_m": [0, 1]},
                                          {"session": "s02", "kind": "gateway_off", "gateway": "gw9"}]}},
     "twin.changes entry 1 (gateway_off in s02): no gateway 'gw9' in the world"),
    ({"publish": {"pseudonymise_macs": True, "mac_key_file": "/nonexistent/key"}},
     "publish.mac_key_file '/nonexistent/key': no such file"),
])
def test_a_setting_naming_what_the_build_lacks_stops_it_before_any_job(tmp_path, override, message):
    bad = config.merge(yaml.safe_load(PROJECT_CONFIG.read_text()), override)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(bad))
    run = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--configfile", str(path)],
                         cwd=REPO_ROOT, capture_output=True, text=True)
    output = run.stdout + run.stderr
    assert run.returncode != 0 and message in output, output[-2000:]
    assert "Job stats" not in output


def test_a_config_checked_once_reads_back_the_same_and_a_bad_one_is_never_kept(tmp_path):
    written = yaml.safe_load(PROJECT_CONFIG.read_text())
    first = config.validate_once(written, tmp_path)
    assert first == config.validate(written) and len(list(tmp_path.iterdir())) == 1
    assert config.validate_once(written, tmp_path) == first
    changed = config.merge(written, {"train": {"max_epochs": 7}})
    assert config.validate_once(changed, tmp_path)["train"]["max_epochs"] == 7
    with pytest.raises(config.ConfigError, match="train.max_epochs"):
        config.validate_once(config.merge(written, {"train": {"max_epochs": "many"}}), tmp_path)
    assert len(list(tmp_path.iterdir())) == 2
