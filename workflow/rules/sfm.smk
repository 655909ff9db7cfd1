# SfM labels: keyframes -> features -> match -> map -> align -> poses, plus an audit against the
# twin's truth. Each session is reconstructed together with the reference images, on its own, so
# adding a session never recomputes another. See docs/sfm.md.

SFM = "results/sfm/{session}"
# Features and match use every core: each image's features and each pair's matches do not depend
# on the threads, and the databases are rewritten in key order (sfm/database.py), so their bytes
# do not either. The mapper's result does: one thread keeps map reproducible to the byte
# (sfm.deterministic); Snakemake then runs two sessions' map jobs side by side instead.
SFM_PARALLEL_THREADS = workflow.cores
MAP_THREADS = 1 if config["sfm"]["deterministic"] else 2


rule keyframes:
    input:
        images="results/images/{session}.parquet",
        image_dir=f"{RAW}/sessions/{{session}}/images",
        site=f"{RAW}/site.json",
    output:
        keyframes=f"{SFM}/keyframes.parquet",
    params:
        settings=settings(
            "keyframes.select",
            "keyframes.interval_s",
            "keyframes.min_flow_px",
            "keyframes.max_interval_s",
        ),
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
        settings=settings(
            "sfm.max_num_features", "sfm.first_octave", "keyframes.others"
        ),
    log:
        "results/logs/features/{session}.log",
    benchmark:
        "results/benchmarks/features/{session}.tsv"
    threads: SFM_PARALLEL_THREADS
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
        settings=settings(
            "sfm.matcher",
            "sfm.overlap",
            "sfm.reference_pairs",
            "sfm.loop_pairs",
            "sfm.vocabulary_words",
            "sfm.seed",
            "keyframes.others",
        ),
    log:
        "results/logs/match/{session}.log",
    benchmark:
        "results/benchmarks/match/{session}.tsv"
    threads: SFM_PARALLEL_THREADS
    resources:
        mem_mb=2000,
        runtime=60,
    conda:
        "../envs/visrssi.yaml"
    script:
        "../scripts/sfm_match.py"


rule map:
    input:
        database=f"{SFM}/database.db",
        keyframes=f"{SFM}/keyframes.parquet",
        site=f"{RAW}/site.json",
        locations=f"{RAW}/reference/locations.txt",
    output:
        sparse=directory(f"{SFM}/sparse"),
        report=f"{SFM}/map.json",
    params:
        # sfm.fallback judges a model by the alignment's check, and by the gaps the poses step
        # can bridge, so map reads those settings too.
        settings=settings(
            "sfm.mapper",
            "sfm.global_above",
            "sfm.chunk_images",
            "sfm.chunk_overlap",
            "sfm.min_registered_fraction",
            "sfm.seed",
            "sfm.deterministic",
            "sfm.fallback",
            "keyframes.others",
            "align.min_common_images",
            "align.max_error_m",
            "align.max_outlier_fraction",
            "align.max_speed_m_s",
            "align.min_kept_fraction",
            "align.planar_prior",
            "poses.max_gap_s",
        ),
    log:
        "results/logs/map/{session}.log",
    benchmark:
        "results/benchmarks/map/{session}.tsv"
    threads: MAP_THREADS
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
        settings=settings(
            "align.min_common_images",
            "align.max_error_m",
            "align.max_outlier_fraction",
            "align.max_speed_m_s",
            "align.min_kept_fraction",
            "align.planar_prior",
        ),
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
        settings=settings(
            "poses.source",
            "poses.max_gap_s",
            "poses.trajectory",
            "window.seconds",
            "poses.max_off_floor_m",
            "poses.min_points",
            "poses.max_reprojection_px",
            "align.max_speed_m_s",
            "align.max_error_m",
        ),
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
        settings=settings("poses.max_gap_s", "poses.trajectory"),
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
