# The dataset chain (docs/dataset.md): filtered readings + poses -> windows -> filled -> split -> normalised
# tables, the paper-format CSV, statistics and the report plots. results/dataset/ holds only what is
# published (docs/dataset.md); the pipeline's working copies, with the MACs as recorded, lie beside it.

from visrssi.dataset.publish import PublishSettings
from visrssi.dataset.settings import (GUARD, PARTS, SPLITS, ExportSettings, InterpolateSettings, SplitSettings,
                                      WindowSettings)

DATASET = "results/dataset"
# Working copies: the unnormalised split tables (the split rule's output), then the normalised ones models read.
SPLIT_TABLES = {name: f"results/split/{name}.parquet" for name in SPLITS}
# The guard's rows (split.guard_s), which no model reads: only the export publishes them.
GUARD_TABLE = f"results/split/{GUARD}.parquet"
DATASET_TABLES = {name: f"results/normalized/{name}.parquet" for name in SPLITS}
NORM = "results/normalized/norm.json"
# The published tables (every column, in dBm), the splits' the card's `configs` point at, and the
# site shipped beside them.
PUBLISHED_TABLES = {name: f"{DATASET}/data/{name}.parquet" for name in PARTS}
SHIPPED_SITE = {"site_out": f"{DATASET}/site/site.json", "locations_out": f"{DATASET}/site/reference_locations.txt"}
# What the chain ends in; common.smk's final_targets() asks for it.
DATASET_TARGETS = (
    list(DATASET_TABLES.values())
    + [NORM]
    + list(PUBLISHED_TABLES.values())
    + list(SHIPPED_SITE.values())
    + expand(f"{DATASET}/csv/{{part}}.csv", part=PARTS)
    + [
        f"{DATASET}/{name}"
        for name in ("stats.json", "split_histograms.png", "rssi_maps.png")
    ]
)


rule window:
    input:
        readings="results/filtered/{session}.parquet",
        poses="results/poses/{session}.parquet",
        site=f"{RAW}/site.json",
    output:
        windows="results/windows/{session}.parquet",
    params:
        settings=settings_of(WindowSettings),
    log:
        "results/logs/window/{session}.log",
    benchmark:
        "results/benchmarks/window/{session}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/dataset_window.py"


rule interpolate:
    input:
        windows="results/windows/{session}.parquet",
    output:
        filled="results/filled/{session}.parquet",
        report="results/interpolate/{session}.json",
    params:
        settings=settings_of(InterpolateSettings),
    log:
        "results/logs/interpolate/{session}.log",
    benchmark:
        "results/benchmarks/interpolate/{session}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/dataset_interpolate.py"


rule split:
    input:
        filled=per_session("results/filled/{session}.parquet"),
    output:
        **SPLIT_TABLES,
        guard=GUARD_TABLE,
        report=f"{DATASET}/split.json",
    params:
        settings=settings_of(SplitSettings),
    log:
        "results/logs/split/split.log",
    benchmark:
        "results/benchmarks/split/split.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/dataset_split.py"


rule normalize:
    input:
        **SPLIT_TABLES,
    output:
        **DATASET_TABLES,
        norm=NORM,
    log:
        "results/logs/normalize/normalize.log",
    benchmark:
        "results/benchmarks/normalize/normalize.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/dataset_normalize.py"


rule export:
    input:
        **SPLIT_TABLES,
        guard=GUARD_TABLE,
        poses=per_session("results/poses/{session}.parquet"),
        fill_reports=per_session("results/interpolate/{session}.json"),
        site=f"{RAW}/site.json",
        locations=f"{RAW}/reference/locations.txt",
        **mac_key_input(),
    output:
        **{f"data_{name}": path for name, path in PUBLISHED_TABLES.items()},
        **{f"csv_{name}": f"{DATASET}/csv/{name}.csv" for name in PARTS},
        **SHIPPED_SITE,
        stats=f"{DATASET}/stats.json",
    params:
        settings=settings_of(ExportSettings, PublishSettings),
    log:
        "results/logs/export/export.log",
    benchmark:
        "results/benchmarks/export/export.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/dataset_export.py"


rule dataset_plots:
    input:
        **SPLIT_TABLES,
        report=f"{DATASET}/split.json",
        site=f"{RAW}/site.json",
    output:
        histograms=report(
            f"{DATASET}/split_histograms.png",
            caption="../report/split_histograms.rst",
            category="Dataset",
            labels={"figure": "split histograms"},
        ),
        rssi_maps=report(
            f"{DATASET}/rssi_maps.png",
            caption="../report/rssi_maps.rst",
            category="Dataset",
            labels={"figure": "RSSI per gateway"},
        ),
    log:
        "results/logs/dataset_plots/dataset_plots.log",
    benchmark:
        "results/benchmarks/dataset_plots/dataset_plots.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/dataset_plots.py"
