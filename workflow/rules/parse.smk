from visrssi.parse.settings import ParseSettings


rule parse:
    input:
        payloads=f"{RAW}/sessions/{{session}}/payloads.jsonl",
        session=f"{RAW}/sessions/{{session}}/session.json",
        site=f"{RAW}/site.json",
    output:
        readings="results/readings/{session}.parquet",
        quarantine="results/quarantine/{session}.parquet",
        images="results/images/{session}.parquet",
        report="results/parse/{session}.json",
    params:
        settings=settings_of(ParseSettings),
    log:
        "results/logs/parse/{session}.log",
    benchmark:
        "results/benchmarks/parse/{session}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/parse.py"
