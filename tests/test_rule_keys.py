"""Every rule selects exactly the config keys its script's settings classes read.

A rule's `settings=settings_of(...)` names classes; its script builds `Class.from_selected(
snakemake.params.settings)` of its own. These tests read each script's `from_selected` calls, resolve
the classes through the script's imports, and hold the keys those classes read under the config
(`rule_keys`) against the keys the job in the DAG was handed.
"""

import ast
from pathlib import Path

import pytest

from visrssi.core import config
from visrssi.provenance.dag import snakemake_jobs
from visrssi.testing.project import PROJECT_CONFIG, REPO_ROOT

SETTINGS_PARAM = "snakemake.params.settings"


def settings_classes(script: Path) -> list:
    """The classes whose from_selected the script calls, and a check that it reads its settings param
    through them only."""
    tree = ast.parse(script.read_text())
    namespace: dict = {}
    for node in tree.body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            exec(compile(ast.Module([node], type_ignores=[]), str(script), "exec"), namespace)
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)
             and n.func.attr == "from_selected"]
    assert all(ast.unparse(c.args[0]) == SETTINGS_PARAM for c in calls), script
    reads = [n for n in ast.walk(tree) if ast.unparse(n) == SETTINGS_PARAM]
    assert len(reads) == len(calls), f"{script} reads {SETTINGS_PARAM} other than through from_selected"
    return [eval(compile(ast.Expression(c.func.value), str(script), "eval"), namespace) for c in calls]


@pytest.mark.parametrize("overrides", [{}, {"filter": {"method": "kalman"}, "evaluate": {"ablation_model": "knn"}}],
                         ids=["defaults", "kalman-knn"])
def test_each_rule_selects_exactly_the_keys_its_scripts_classes_read(overrides):
    whole = config.load(PROJECT_CONFIG, overrides)
    jobs = [j for j in snakemake_jobs(REPO_ROOT, config=overrides) if j.script]
    checked = set()
    for job in jobs:
        classes = settings_classes(REPO_ROOT / job.script)
        expected = {key for c in classes for key in c.rule_keys(whole, job.wildcards)}
        assert job.params == sorted(expected), (job.rule, job.wildcards)
        checked.add(job.rule)
    assert {"filter", "train", "ablation", "survey", "dataset_card", "normalize"} <= checked
