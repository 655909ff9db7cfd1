# SfM labels: keyframes -> features -> match -> map -> align -> poses, plus an audit against the
# twin's truth. Each session is reconstructed together with the reference images, on its own, so
# adding a session never recomputes another. See docs/sfm.md.

from visrssi.sfm.settings import (AlignSettings, FeatureSettings, KeyframeSettings, MapSettings, MatchSettings,
                                  PoseSettings)
from visrssi.trajectory.settings import TrajectorySettings

SFM = "results/sfm/{session}"
# Features run threaded whatever sfm.deterministic says: each image's features do not depend on
# the threads, and the database is rewritten in key order (sfm/database.py), so its bytes do not
# either. Two threads fill the 2-core reference machine; Snakemake lowers them to --cores, and
# `--set-threads features=N` gives a bigger host (or a cluster's nodes, where --cores is not set)
# more. Match and map do depend on the threads (pycolmap's threaded matcher now and then matches a
# pair differently), so sfm.deterministic runs them on one thread, and Snakemake then runs two
# sessions' jobs side by side instead.
FEATURE_THREADS = 2
MATCH_MAP_THREADS = 1 if config["sfm"]["deterministic"] else 2


rule keyframes:
    input:
        images="results/images/{session}.parquet",
        image_dir=f"{RAW}/sessions/{{session}}/images",
        site=f"{RAW}/site.json",
    output:
        keyframes=f"{SFM}/keyframes.parquet",
    params:
        settings=settings_of(KeyframeSettings),
    log:
        "results/logs/keyframes/{session}.log",
    benchmark:
        "results/benchmarks/keyframes/{session}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/sfm_keyframes.py"


rule features:
    input:
        keyframes=f"{SFM}/keyframes.parquet",
        image_dir=f"{RAW}/sessions/{{session}}/images",
        reference_dir=f"{RAW}/reference/images",
        site=f"{RAW}/site.json",
    output:
        database=f"{SFM}/features.db",
    params:
        settings=settings_of(FeatureSettings),
    log:
        "results/logs/features/{session}.log",
    benchmark:
        "results/benchmarks/features/{session}.tsv"
    threads: FEATURE_THREADS
    resources:
        mem_mb=2000,
        runtime=30,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/sfm_features.py"


rule match:
    input:
        features=f"{SFM}/features.db",
        keyframes=f"{SFM}/keyframes.parquet",
    output:
        database=f"{SFM}/database.db",
        pairs=f"{SFM}/pairs.txt",
    params:
        settings=settings_of(MatchSettings),
    log:
        "results/logs/match/{session}.log",
    benchmark:
        "results/benchmarks/match/{session}.tsv"
    threads: MATCH_MAP_THREADS
    resources:
        mem_mb=2000,
        runtime=60,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/sfm_match.py"


# A session longer than one chunk: each chunk is mapped as its own job, so two cores or a cluster's
# nodes map one session at once, and the map job merges them (docs/sfm.md, "Long sessions").
rule map_chunk:
    input:
        database=f"{SFM}/database.db",
        keyframes=f"{SFM}/keyframes.parquet",
        site=f"{RAW}/site.json",
        locations=f"{RAW}/reference/locations.txt",
    output:
        sparse=directory(f"{SFM}/chunks/{{chunk}}"),
        report=f"{SFM}/chunks/{{chunk}}.json",
    params:
        settings=settings_of(MapSettings),
        span=lambda wildcards: [chunk_plan(wildcards.session)[wildcards.chunk].start_s,
                                chunk_plan(wildcards.session)[wildcards.chunk].end_s],
    wildcard_constraints:
        chunk=r"c\d\d",
    log:
        "results/logs/map_chunk/{session}/{chunk}.log",
    benchmark:
        "results/benchmarks/map_chunk/{session}-{chunk}.tsv"
    threads: MATCH_MAP_THREADS
    resources:
        mem_mb=4000,
        runtime=60,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/sfm_map_chunk.py"


rule map:
    input:
        unpack(chunk_models),
        database=f"{SFM}/database.db",
        keyframes=f"{SFM}/keyframes.parquet",
        site=f"{RAW}/site.json",
        locations=f"{RAW}/reference/locations.txt",
    output:
        sparse=directory(f"{SFM}/sparse"),
        report=f"{SFM}/map.json",
    params:
        # sfm.fallback judges a model by the alignment's check, and by the gaps the poses step
        # can bridge, so map reads those settings too (MapSettings).
        settings=settings_of(MapSettings),
        chunks=chunk_spans,
    log:
        "results/logs/map/{session}.log",
    benchmark:
        "results/benchmarks/map/{session}.tsv"
    threads: MATCH_MAP_THREADS
    resources:
        mem_mb=4000,
        runtime=120,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/sfm_map.py"


rule align:
    input:
        sparse=f"{SFM}/sparse",
        locations=f"{RAW}/reference/locations.txt",
        keyframes=f"{SFM}/keyframes.parquet",
    output:
        aligned=directory(f"{SFM}/aligned"),
        report="results/align/{session}.json",
    params:
        settings=settings_of(AlignSettings),
    log:
        "results/logs/align/{session}.log",
    benchmark:
        "results/benchmarks/align/{session}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/sfm_align.py"


# SfM poses need the aligned model; `poses.source: truth` needs only the twin's truth, and a
# trajectory-labelled session only its trajectory, so the SfM rules then drop out of the DAG
# (labels.smk picks the source per session).


rule poses:
    input:
        unpack(poses_input),
    output:
        poses="results/poses/{session}.parquet",
    params:
        settings=settings_of(PoseSettings),
    log:
        "results/logs/poses/{session}.log",
    benchmark:
        "results/benchmarks/poses/{session}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/sfm_poses.py"


rule audit:
    input:
        unpack(audit_reference),
        poses="results/poses/{session}.parquet",
        keyframes=f"{SFM}/keyframes.parquet",
    output:
        summary=f"{SFM}/audit.json",
        errors=f"{SFM}/audit.parquet",
    params:
        settings=settings_of(TrajectorySettings),
    log:
        "results/logs/audit/{session}.log",
    benchmark:
        "results/benchmarks/audit/{session}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/sfm_audit.py"
