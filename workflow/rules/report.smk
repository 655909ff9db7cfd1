# The comparison of the models and the ablation, as files and as `snakemake --report` entries.

REPORT = "results/report"
# What the model stage ends in; common.smk's final_targets() asks for it.
MODEL_TARGETS = [
    f"{REPORT}/{name}"
    for name in ("models.csv", "models.md", "rec_curves.png", "ablation.csv", "ablation.md", "ablation.png")
]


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
        settings=settings("models"),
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
        settings=settings("evaluate.ablation_model"),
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
