# Pretraining on a radio-only twin of the recorded site (docs/models.md, "Pretraining on a twin of
# the recorded site"): with `source: recorded` and pretrain.enabled, the radio model is fitted per
# gateway to the training windows, walks over the site's free floor sample windows with it, and
# the model jobs list them (common.smk's train_inputs) and the networks read them.

from visrssi.pretrain.settings import PretrainFitSettings, PretrainSampleSettings, PretrainTrainSettings

PRETRAIN_FIT = {"fit": "results/pretrain/radio_fit.json", "radio_map": "results/pretrain/radio_map.parquet"}
PRETRAIN_WINDOWS = "results/pretrain/windows.parquet"
PRETRAINING = PretrainTrainSettings.from_config(config).active


if PRETRAINING:

    rule pretrain_fit:
        input:
            train=SPLIT_TABLES["train"],
            site=f"{RAW}/site.json",
        output:
            **PRETRAIN_FIT,
        params:
            settings=settings_of(PretrainFitSettings),
        log:
            "results/logs/pretrain_fit/pretrain_fit.log",
        benchmark:
            "results/benchmarks/pretrain_fit/pretrain_fit.tsv"
        threads: 1
        resources:
            mem_mb=2000,
            runtime=10,
        conda:
            "../envs/visrssi.yaml"
        script:
            "../scripts/pretrain_fit.py"

    rule pretrain_sample:
        input:
            **PRETRAIN_FIT,
            site=f"{RAW}/site.json",
            norm=NORM,
        output:
            windows=PRETRAIN_WINDOWS,
        params:
            settings=settings_of(PretrainSampleSettings),
        log:
            "results/logs/pretrain_sample/pretrain_sample.log",
        benchmark:
            "results/benchmarks/pretrain_sample/pretrain_sample.tsv"
        threads: 1
        resources:
            mem_mb=3000,
            runtime=30,
        conda:
            "../envs/visrssi.yaml"
        script:
            "../scripts/pretrain_sample.py"
