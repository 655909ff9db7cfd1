"""Scale-out readiness: every rule sizes its jobs, and the profiles hold only real Snakemake options."""

import pytest
import yaml
from snakemake.cli import get_argument_parser

from visrssi.provenance import dag
from visrssi.testing.project import REPO_ROOT, project_copy, run


PROFILES = sorted((REPO_ROOT / "profiles").glob("*/config.yaml"))


def test_every_rule_declares_threads_memory_and_runtime():
    with dag.loaded_workflow(REPO_ROOT) as workflow:
        rules = [rule for rule in workflow.rules if rule.output]
        lacking = []
        for rule in rules:
            declared = rule.ruleinfo.resources[1] if rule.ruleinfo.resources else {}
            missing = [name for name in ("mem_mb", "runtime") if name not in declared]
            missing += ["threads"] if rule.ruleinfo.threads is None else []
            if missing:
                lacking.append(f"{rule.name} lacks {', '.join(missing)}")
    assert len(rules) > 1
    assert not lacking, "; ".join(lacking)


def test_there_is_a_local_and_a_slurm_profile():
    assert {p.parent.name for p in PROFILES} >= {"local", "slurm"}


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: p.parent.name)
def test_profile_keys_are_snakemake_options(profile):
    options = get_argument_parser()._option_string_actions
    keys = yaml.safe_load(profile.read_text())
    assert keys and not [k for k in keys if f"--{k}" not in options]


def test_the_slurm_profiles_groups_name_rules_and_form_a_dag(tmp_path):
    # A group may not hold jobs on both sides of a job outside it (Snakemake refuses the DAG): the
    # SfM jobs lie between a session's two groups, and training between the site's two, so the full
    # tiny twin's DAG must plan with them.
    groups = yaml.safe_load((REPO_ROOT / "profiles" / "slurm" / "config.yaml").read_text())["groups"]
    with dag.loaded_workflow(REPO_ROOT) as workflow:
        rules = {rule.name for rule in workflow.rules}
    assert groups and {entry.split("=")[0] for entry in groups} <= rules
    root = project_copy(tmp_path / "project")
    planned = run(["snakemake", "-n", "--executor", "dryrun", "--groups", *groups, "--", "all"], root).stdout
    assert planned.count("Group job session_raw") == planned.count("Group job session_labels") == 2
    assert planned.count("Group job site_dataset") == planned.count("Group job site_reports") == 1
