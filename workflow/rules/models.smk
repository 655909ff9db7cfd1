# Localisation models (docs/models.md): fit each on the dataset splits, score it on test, and
# train the ablation model on growing shares of the training data. The networks (`train`) read the
# train and pretrain sections and the pretraining windows; the other models (`fit`) only the
# seeds, so a network-only setting reruns no KNN, no Gaussian process and no forest.

from visrssi.models.catalogue import MODEL_FILES, MODELS
from visrssi.models.families import NEURAL
from visrssi.models.job import ModelJob

ABLATION_MODEL = config["evaluate"]["ablation_model"]
ENABLED_MODELS = [name for name in MODELS if config["models"][name]["enabled"]]
# The metrics of every ablation share: 100 % is the model's own run, the others train again.
ABLATION_METRICS = [
    f"results/models/{ABLATION_MODEL}/metrics.json"
    if p == 100
    else f"results/ablation/train_{p}/metrics.json"
    for p in sorted(set(config["evaluate"]["ablation_percents"]))
]


wildcard_constraints:
    model="|".join(MODELS),
    percent=r"\d+",


rule train:
    wildcard_constraints:
        model="|".join(NEURAL),
    input:
        **train_inputs(network=True),
    output:
        **{key: f"results/models/{{model}}/{name}" for key, name in MODEL_FILES.items()},
    params:
        settings=lambda wildcards: settings_of(ModelJob, model=wildcards.model),
    log:
        "results/logs/train/{model}.log",
    benchmark:
        "results/benchmarks/train/{model}.tsv"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/models_train.py"


use rule train as fit with:
    wildcard_constraints:
        model="|".join(name for name in MODELS if name not in NEURAL),
    input:
        **train_inputs(network=False),
    log:
        "results/logs/fit/{model}.log",
    benchmark:
        "results/benchmarks/fit/{model}.tsv"


rule ablation:
    input:
        **train_inputs(network=ABLATION_MODEL in NEURAL),
    output:
        **{key: f"results/ablation/train_{{percent}}/{name}" for key, name in MODEL_FILES.items()},
    params:
        settings=settings_of(ModelJob),
    log:
        "results/logs/ablation/train_{percent}.log",
    benchmark:
        "results/benchmarks/ablation/train_{percent}.tsv"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/models_train.py"
