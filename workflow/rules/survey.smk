# Know the dataset (docs/coverage.md): coverage on the floor plan, drift of the radio map between
# sessions, where the models fail and where to survey next, and the dataset card.

from visrssi.dataset.settings import CardSettings, DriftSettings
from visrssi.survey.settings import CoverageSettings, SurveySettings

SURVEY = "results/survey"
# The card reads the SfM audits where the labels were audited against truth or a trajectory.
CARD_AUDITS = [f"results/sfm/{s}/audit.json" for s in audited_sessions()]
SURVEY_TARGETS = [
    f"{DATASET}/README.md",
    f"{DATASET}/coverage.csv",
    f"{SURVEY}/waypoints.csv",
    f"{SURVEY}/cell_errors.csv",
    f"{SURVEY}/drift_sessions.csv",
    f"{REPORT}/coverage.png",
    f"{REPORT}/cell_errors.png",
    f"{REPORT}/waypoints.png",
    f"{REPORT}/drift.png",
]


rule drift:
    input:
        filled=per_session("results/filled/{session}.parquet"),
        windows=per_session("results/windows/{session}.parquet"),
    output:
        sessions=report(
            f"{SURVEY}/drift_sessions.csv",
            caption="../report/drift_table.rst",
            category="Dataset",
            labels={"figure": "drift table"},
        ),
        summary=f"{SURVEY}/drift.json",
        figure=report(
            f"{REPORT}/drift.png",
            caption="../report/drift.rst",
            category="Dataset",
            labels={"figure": "drift between sessions"},
        ),
    params:
        settings=settings_of(DriftSettings),
    log:
        "results/logs/drift/drift.log",
    benchmark:
        "results/benchmarks/drift/drift.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/survey_drift.py"


rule coverage:
    input:
        **SPLIT_TABLES,
        site=f"{RAW}/site.json",
    output:
        table=f"{DATASET}/coverage.csv",
        figure=report(
            f"{REPORT}/coverage.png",
            caption="../report/coverage.rst",
            category="Dataset",
            labels={"figure": "coverage"},
        ),
    params:
        settings=settings_of(CoverageSettings),
    log:
        "results/logs/coverage/coverage.log",
    benchmark:
        "results/benchmarks/coverage/coverage.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/survey_coverage.py"


rule survey:
    input:
        coverage=f"{DATASET}/coverage.csv",
        site=f"{RAW}/site.json",
        models=f"{REPORT}/models.csv",
        predictions=expand("results/models/{model}/predictions.parquet", model=ENABLED_MODELS),
    output:
        errors=f"{SURVEY}/cell_errors.csv",
        waypoints=f"{SURVEY}/waypoints.csv",
        error_figure=report(
            f"{REPORT}/cell_errors.png",
            caption="../report/cell_errors.rst",
            category="Dataset",
            labels={"figure": "error per test cell"},
        ),
        waypoint_figure=report(
            f"{REPORT}/waypoints.png",
            caption="../report/waypoints.rst",
            category="Dataset",
            labels={"figure": "next survey"},
        ),
    params:
        settings=settings_of(CoverageSettings, SurveySettings),
    log:
        "results/logs/survey/survey.log",
    benchmark:
        "results/benchmarks/survey/survey.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/survey_waypoints.py"


rule dataset_card:
    input:
        **{f"data_{name}": path for name, path in PUBLISHED_TABLES.items()},
        site=SHIPPED_SITE["site_out"],
        parse=per_session("results/parse/{session}.json"),
        poses=per_session("results/poses/{session}.parquet"),
        split=f"{DATASET}/split.json",
        stats=f"{DATASET}/stats.json",
        coverage=f"{DATASET}/coverage.csv",
        drift=f"{SURVEY}/drift_sessions.csv",
        audits=CARD_AUDITS,
    output:
        card=f"{DATASET}/README.md",
    params:
        settings=settings_of(CardSettings),
    log:
        "results/logs/dataset_card/dataset_card.log",
    benchmark:
        "results/benchmarks/dataset_card/dataset_card.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/dataset_card.py"
