"""The `visrssi` command as a user meets it: its version, what each sub-command does, and one-line
errors that name the missing path."""

import subprocess
import sys
from pathlib import Path

import pytest

from visrssi import cli

VISRSSI = str(Path(sys.executable).parent / "visrssi")


def visrssi(*args, cwd=None):
    return subprocess.run([VISRSSI, *args], capture_output=True, text=True, cwd=cwd)


def test_version_names_the_installed_package():
    result = visrssi("--version")
    assert result.returncode == 0 and result.stdout.strip().startswith("visrssi ")
    assert result.stdout.split()[1][0].isdigit()


def test_every_sub_command_says_what_it_does():
    parser = cli.build_parser()
    commands = parser._subparsers._group_actions[0]
    assert "registered by its own module" not in parser.format_help()
    for name, sub in commands.choices.items():
        assert sub.description and len(sub.description) > 30, name
    assert "dvc.lock" in commands.choices["lineage"].description


@pytest.mark.parametrize("args, message", [
    (["locate", "results/models/nonexistent", "payloads.jsonl"],
     "visrssi locate: results/models/nonexistent: no such model folder"),
    (["export", "results/models/nonexistent"], "visrssi export: results/models/nonexistent: no such model folder"),
])
def test_a_missing_path_is_named_as_missing_in_one_line(tmp_path, args, message):
    result = visrssi(*args, cwd=tmp_path)
    assert result.returncode == 1 and result.stdout == ""
    assert result.stderr.startswith(message) and result.stderr.count("\n") == 1
    assert "Traceback" not in result.stderr and "ERROR" not in result.stderr


def test_each_command_is_registered_by_the_module_that_the_cli_imports_for_it():
    # `visrssi run-job` imports only its own module; a command listed under the wrong one would
    # be missing from its parser
    for name in cli.COMMAND_MODULES:
        commands = cli.build_parser(name)._subparsers._group_actions[0].choices
        assert name in commands, name
    everything = cli.build_parser()._subparsers._group_actions[0].choices
    assert set(everything) == set(cli.COMMAND_MODULES)
