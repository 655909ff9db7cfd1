# VisRSSI: from a robot's walk to a labelled RSSI fingerprint dataset and trained models.
# The DAG lives in workflow/rules/; dvc.yaml mirrors it (regenerate with `visrssi dvc-sync`).

configfile: "config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"


wildcard_constraints:
    session=SESSION_ID,


include: "workflow/rules/twin.smk"
include: "workflow/rules/parse.smk"
include: "workflow/rules/filter.smk"
include: "workflow/rules/labels.smk"
include: "workflow/rules/chunks.smk"
include: "workflow/rules/sfm.smk"
include: "workflow/rules/dataset.smk"
include: "workflow/rules/pretrain.smk"
include: "workflow/rules/models.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/survey.smk"


# Every rule's script gets its package modules as the input `code`, so editing one reruns its jobs.
add_code_inputs(workflow)


rule all:
    default_target: True
    input:
        final_targets(),


onstart:
    keep_dvc_yaml_in_step(log)


onsuccess:
    record_in_dvc_lock(log)


onerror:
    print("VisRSSI: a job failed; its log is under results/logs/<rule>/.", file=sys.stderr)
