# The synthetic twin (docs/twin.md): with `source: twin` it writes the raw contract under RAW, the
# same files a collector records. With `source: recorded` these rules do not exist and RAW is
# used as the user provides it.

from visrssi.twin.settings import TwinSessionSettings, TwinSiteSettings

if config["source"] == "twin":

    rule twin_site:
        output:
            site=f"{RAW}/site.json",
            reference_images=directory(f"{RAW}/reference/images"),
            locations=f"{RAW}/reference/locations.txt",
        params:
            settings=settings_of(TwinSiteSettings),
        log:
            "results/logs/twin_site/twin_site.log",
        benchmark:
            "results/benchmarks/twin_site/twin_site.tsv"
        threads: 2
        resources:
            mem_mb=2000,
            runtime=10,
        conda:
            "../envs/visrssi.yaml"
        script:
            "../scripts/twin_site.py"

    rule twin_session:
        output:
            session=f"{RAW}/sessions/{{session}}/session.json",
            payloads=f"{RAW}/sessions/{{session}}/payloads.jsonl",
            images=directory(f"{RAW}/sessions/{{session}}/images"),
            truth=f"{RAW}/truth/{{session}}.parquet",
            rssi_truth=f"{RAW}/truth/rssi/{{session}}.parquet",
            changes_truth=f"{RAW}/truth/changes/{{session}}.json",
        params:
            settings=settings_of(TwinSessionSettings),
        log:
            "results/logs/twin_session/{session}.log",
        benchmark:
            "results/benchmarks/twin_session/{session}.tsv"
        # the frames render in this many processes; a radio-only session renders none
        threads: 2 if config["twin"]["render"] else 1
        resources:
            mem_mb=3000,
            runtime=30,
        conda:
            "../envs/visrssi.yaml"
        script:
            "../scripts/twin_session.py"
