# The comparison of the models and the ablation, and each session's labels, as files and as
# `snakemake --report` entries.

from visrssi.dataset.settings import FilterComparisonSettings
from visrssi.report.settings import AblationSettings, ModelTableSettings
from visrssi.trajectory.settings import TrajectorySettings

REPORT = "results/report"
# The twin's truth, where there is one, is drawn under the labels; the audit needs it and SfM.
AUDITED = config["source"] == "twin" and config["poses"]["source"] == "sfm"
# What the model stage and the report end in; common.smk's final_targets() asks for it.
MODEL_TARGETS = (
    [
        f"{REPORT}/{name}"
        for name in ("models.csv", "models.md", "rec_curves.png", "ablation.csv", "ablation.md", "ablation.png",
                     "training_size.rst")
    ]
    + per_session(f"{REPORT}/trajectories/{{session}}.png")
    + (per_session(f"{REPORT}/audit/{{session}}.png") if AUDITED else [])
)


rule report_models:
    input:
        metrics=expand("results/models/{model}/metrics.json", model=ENABLED_MODELS),
        rec=expand("results/models/{model}/rec.csv", model=ENABLED_MODELS),
    output:
        csv=report(
            f"{REPORT}/models.csv",
            caption="../report/models_table.rst",
            category="Models",
            labels={"figure": "comparison table"},
        ),
        md=f"{REPORT}/models.md",
        rec=report(
            f"{REPORT}/rec_curves.png",
            caption="../report/rec_curves.rst",
            category="Models",
            labels={"figure": "REC curves"},
        ),
    params:
        settings=settings_of(ModelTableSettings),
    log:
        "results/logs/report_models/report_models.log",
    benchmark:
        "results/benchmarks/report_models/report_models.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/report_models.py"


rule report_ablation:
    input:
        metrics=ABLATION_METRICS,
    output:
        csv=report(
            f"{REPORT}/ablation.csv",
            caption="../report/ablation.rst",
            category="Models",
            labels={"figure": "training-size ablation table"},
        ),
        md=f"{REPORT}/ablation.md",
        plot=report(
            f"{REPORT}/ablation.png",
            caption="../report/ablation.rst",
            category="Models",
            labels={"figure": "training-size ablation"},
        ),
    params:
        settings=settings_of(AblationSettings),
    log:
        "results/logs/report_ablation/report_ablation.log",
    benchmark:
        "results/benchmarks/report_ablation/report_ablation.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/report_ablation.py"


# Included by the model table's caption (models_table.rst), so the warning sits on the table.
rule report_training_size:
    input:
        models=f"{REPORT}/models.csv",
        ablation=f"{REPORT}/ablation.csv",
        split=f"{DATASET}/split.json",
    output:
        note=f"{REPORT}/training_size.rst",
    params:
        settings=settings_of(AblationSettings),
    log:
        "results/logs/report_training_size/report_training_size.log",
    benchmark:
        "results/benchmarks/report_training_size/report_training_size.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/report_training_size.py"


rule report_trajectory:
    input:
        unpack(path_beside_labels),
        poses="results/poses/{session}.parquet",
        site=f"{RAW}/site.json",
        locations=f"{RAW}/reference/locations.txt",
    output:
        plot=report(
            f"{REPORT}/trajectories/{{session}}.png",
            caption="../report/trajectory.rst",
            category="Labels",
            labels={"session": "{session}", "figure": "trajectory"},
        ),
    params:
        settings=settings_of(TrajectorySettings),
    log:
        "results/logs/report_trajectory/{session}.log",
    benchmark:
        "results/benchmarks/report_trajectory/{session}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/report_trajectory.py"


rule report_audit:
    input:
        summary="results/sfm/{session}/audit.json",
        errors="results/sfm/{session}/audit.parquet",
    output:
        plot=report(
            f"{REPORT}/audit/{{session}}.png",
            caption="../report/audit.rst",
            category="Labels",
            labels={"session": "{session}", "figure": "audit against truth"},
        ),
    log:
        "results/logs/report_audit/{session}.log",
    benchmark:
        "results/benchmarks/report_audit/{session}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/report_audit.py"


# The RSSI filters compared on this run's readings (docs/filters.md): every method, whatever
# `filter.method` is, against the twin's noise-free signal when there is one.
FILTER_REPORT = {name: f"{REPORT}/{name}" for name in ("filters.csv", "filters.md", "filters.png")}


rule report_filters:
    input:
        readings=per_session("results/readings/{session}.parquet"),
        truth=per_session(f"{RAW}/truth/rssi/{{session}}.parquet") if config["source"] == "twin" else [],
        site=f"{RAW}/site.json",
    output:
        csv=report(
            FILTER_REPORT["filters.csv"],
            caption="../report/filters_table.rst",
            category="RSSI filters",
            labels={"figure": "filter comparison table"},
        ),
        md=FILTER_REPORT["filters.md"],
        figure=report(
            FILTER_REPORT["filters.png"],
            caption="../report/filters.rst",
            category="RSSI filters",
            labels={"figure": "one series, each filter"},
        ),
    params:
        settings=settings_of(FilterComparisonSettings),
    log:
        "results/logs/report_filters/report_filters.log",
    benchmark:
        "results/benchmarks/report_filters/report_filters.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/report_filters.py"
