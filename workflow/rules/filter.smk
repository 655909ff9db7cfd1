# The RSSI filter (docs/filters.md): each (gateway, beacon) series of a session's readings, filtered
# by `filter.method`; window reads the result. A rule hands the job only the keys of the chosen
# method, so changing another method's parameters reruns nothing.

from visrssi.dataset.settings import FilterSettings


rule filter:
    input:
        readings="results/readings/{session}.parquet",
    output:
        filtered="results/filtered/{session}.parquet",
    params:
        settings=settings_of(FilterSettings),
    log:
        "results/logs/filter/{session}.log",
    benchmark:
        "results/benchmarks/filter/{session}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/dataset_filter.py"
