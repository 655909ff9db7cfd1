# Helpers for the rule files (config validation, session listing, the final targets).

import sys
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version

from visrssi.core import config as visrssi_config
from visrssi.dataset.publish import PublishError, PublishSettings, mac_key
from visrssi.twin.changes import ChangeError
from visrssi.twin.world import WorldError, check_changes
from visrssi.provenance import dvc_lock, dvc_sync
from visrssi.provenance.code_deps import add_code_inputs
from visrssi.contract.sessions import SESSION_ID, SessionListSettings, session_ids

min_version("9.27")

try:
    config.update(visrssi_config.validate_once(config, Path(".snakemake") / "visrssi"))
except visrssi_config.ConfigError as err:
    raise WorkflowError(f"config.yaml: {err}") from None

RAW = config["raw_dir"]
SESSIONS = session_ids(SessionListSettings.from_config(config))

if not SESSIONS:
    raise WorkflowError(
        f"no sessions found: with source: recorded, put each session in {RAW}/sessions/<id>/ "
        "with a payloads.jsonl (see docs/data-format.md), or set source: twin"
    )

# Settings that name a session, a gateway or a file the build lacks stop the run before any job.
try:
    check_changes(config["source"], config["twin"], SESSIONS)
    mac_key(PublishSettings.from_config(config))
except (ChangeError, WorldError, PublishError) as err:
    raise WorkflowError(f"config.yaml: {err}") from None


# `params: settings=settings_of(WindowSettings)` hands a rule exactly the config keys its script's
# settings classes read (Class.rule_keys); Snakemake reruns on their change and the DVC generator
# lists them as the stage's params.
def settings_of(*classes, **wildcards):
    keys = (key for settings_class in classes for key in settings_class.rule_keys(config, wildcards))
    return visrssi_config.select(config, *dict.fromkeys(keys))


def mac_key_input():
    """The MAC pseudonyms' key file as the export's input when pseudonymising, so a new key reruns it."""
    publish = config["publish"]
    return {"mac_key": publish["mac_key_file"]} if publish["pseudonymise_macs"] else {}


def train_inputs(network):
    """A model job's inputs: the dataset tables, and for a network with pretraining the twin's
    windows (pretrain.smk), which only the networks read."""
    pretrain = {"pretrain": PRETRAIN_WINDOWS} if network and PRETRAINING else {}
    return {**DATASET_TABLES, "norm": NORM, "site": f"{RAW}/site.json", **pretrain}


def per_session(pattern):
    return expand(pattern, session=SESSIONS)


def final_targets():
    return (
        per_session("results/parse/{session}.json") + sfm_targets() + DATASET_TARGETS + MODEL_TARGETS
        + list(FILTER_REPORT.values()) + SURVEY_TARGETS
    )


def sfm_targets():
    targets = per_session("results/poses/{session}.parquet")
    return targets + [f"results/sfm/{s}/audit.json" for s in audited_sessions()]


def keep_dvc_yaml_in_step(log_file):
    """Before jobs run, regenerate dvc.yaml, so that sessions added or removed since reach DVC."""
    dvc_sync.keep_in_step()


def record_in_dvc_lock(log_file):
    """After a successful run, record what was built in dvc.lock so both tools agree."""
    dvc_lock.commit_built(workflow.dag.jobs)
