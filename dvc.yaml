# Generated from the Snakefile by `visrssi dvc-sync`; do not edit by hand.
# tests/test_dvc_sync.py fails whenever this file and the Snakefile drift apart.
# A cmd ends in `# deps <digest>` of its dep list: DVC reruns a stage for a changed cmd,
# but not for a dep that left dvc.yaml (a removed session). Outs `persist`, which turns
# off DVC's run-cache: a run-cache restore would leave Snakemake's metadata behind.
stages:
  ablation:
    foreach:
    - '25'
    - '50'
    - '75'
    do:
      cmd: 'visrssi run-job ablation -- results/ablation/train_${item}/model.pt results/ablation/train_${item}/metrics.json
        results/ablation/train_${item}/timing.json results/ablation/train_${item}/predictions.parquet
        results/ablation/train_${item}/rec.csv results/ablation/train_${item}/settings.json  # deps c2547ecb03e8'
      deps:
      - data/raw/site.json
      - results/normalized/norm.json
      - results/normalized/test.parquet
      - results/normalized/train.parquet
      - results/normalized/val.parquet
      - workflow/scripts/models_train.py
      - results/code/models_train.md5
      params:
      - config.yaml:
        - align.max_speed_m_s
        - filter.method
        - interpolate
        - models.per_gateway_lstm.fc_layers
        - models.per_gateway_lstm.hidden
        - models.per_gateway_lstm.lr
        - models.per_gateway_lstm.window_s
        - parse
        - pretrain.enabled
        - source
        - track.enabled
        - track.motion_sd_m_per_sqrt_s
        - track.particles
        - train.augment
        - train.batch_size
        - train.lr_halve_every
        - train.max_epochs
        - train.patience
        - train.search
        - train.seed
        - train.seeds
        - train.time_budget_s
        - train.val_smoothing
        - window
      outs:
      - results/ablation/train_${item}/model.pt:
          persist: true
      - results/ablation/train_${item}/timing.json:
          persist: true
      - results/ablation/train_${item}/predictions.parquet:
          persist: true
      - results/ablation/train_${item}/settings.json:
          persist: true
      metrics:
      - results/ablation/train_${item}/metrics.json:
          persist: true
      plots:
      - results/ablation/train_${item}/rec.csv:
          persist: true
  align:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job align -- results/sfm/${item}/aligned results/align/${item}.json  # deps f26d8dc1d9de'
      deps:
      - data/raw/reference/locations.txt
      - results/sfm/${item}/keyframes.parquet
      - results/sfm/${item}/sparse
      - workflow/scripts/sfm_align.py
      - results/code/sfm_align.md5
      params:
      - config.yaml:
        - align.max_error_m
        - align.max_outlier_fraction
        - align.max_speed_m_s
        - align.min_common_images
        - align.planar_prior
      outs:
      - results/sfm/${item}/aligned:
          persist: true
      - results/align/${item}.json:
          persist: true
  audit:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job audit -- results/sfm/${item}/audit.json results/sfm/${item}/audit.parquet  #
        deps 8460a6f01240'
      deps:
      - data/raw/truth/${item}.parquet
      - results/poses/${item}.parquet
      - results/sfm/${item}/keyframes.parquet
      - workflow/scripts/sfm_audit.py
      - results/code/sfm_audit.md5
      params:
      - config.yaml:
        - poses.max_gap_s
      outs:
      - results/sfm/${item}/audit.json:
          persist: true
      - results/sfm/${item}/audit.parquet:
          persist: true
  coverage:
    cmd: 'visrssi run-job coverage -- results/dataset/coverage.csv results/report/coverage.png  # deps
      e28a327e4d69'
    deps:
    - data/raw/site.json
    - results/split/test.parquet
    - results/split/train.parquet
    - results/split/val.parquet
    - workflow/scripts/survey_coverage.py
    - results/code/survey_coverage.md5
    outs:
    - results/dataset/coverage.csv:
        persist: true
    - results/report/coverage.png:
        persist: true
  dataset_card:
    cmd: 'visrssi run-job dataset_card -- results/dataset/README.md  # deps 8095ec0e5b96'
    deps:
    - results/dataset/coverage.csv
    - results/dataset/data/guard.parquet
    - results/dataset/data/test.parquet
    - results/dataset/data/train.parquet
    - results/dataset/data/val.parquet
    - results/dataset/site/site.json
    - results/dataset/split.json
    - results/dataset/stats.json
    - results/parse/s01.json
    - results/parse/s02.json
    - results/poses/s01.parquet
    - results/poses/s02.parquet
    - results/sfm/s01/audit.json
    - results/sfm/s02/audit.json
    - results/survey/drift_sessions.csv
    - workflow/scripts/dataset_card.py
    - results/code/dataset_card.md5
    params:
    - config.yaml:
      - parse.rssi_min_dbm
      - poses.source
      - source
      - window.seconds
    outs:
    - results/dataset/README.md:
        persist: true
  dataset_plots:
    cmd: 'visrssi run-job dataset_plots -- results/dataset/split_histograms.png results/dataset/rssi_maps.png  #
      deps 68c5c4826e95'
    deps:
    - data/raw/site.json
    - results/dataset/split.json
    - results/split/test.parquet
    - results/split/train.parquet
    - results/split/val.parquet
    - workflow/scripts/dataset_plots.py
    - results/code/dataset_plots.md5
    outs:
    - results/dataset/split_histograms.png:
        persist: true
    - results/dataset/rssi_maps.png:
        persist: true
  drift:
    cmd: 'visrssi run-job drift -- results/survey/drift_sessions.csv results/survey/drift.json results/report/drift.png  #
      deps 1f2783211227'
    deps:
    - results/filled/s01.parquet
    - results/filled/s02.parquet
    - results/windows/s01.parquet
    - results/windows/s02.parquet
    - workflow/scripts/survey_drift.py
    - results/code/survey_drift.md5
    outs:
    - results/survey/drift_sessions.csv:
        persist: true
    - results/survey/drift.json:
        persist: true
    - results/report/drift.png:
        persist: true
  export:
    cmd: 'visrssi run-job export -- results/dataset/data/train.parquet results/dataset/data/val.parquet
      results/dataset/data/test.parquet results/dataset/data/guard.parquet results/dataset/csv/train.csv
      results/dataset/csv/val.csv results/dataset/csv/test.csv results/dataset/csv/guard.csv results/dataset/site/site.json
      results/dataset/site/reference_locations.txt results/dataset/stats.json  # deps 57eebe6b6ed0'
    deps:
    - data/raw/reference/locations.txt
    - data/raw/site.json
    - results/interpolate/s01.json
    - results/interpolate/s02.json
    - results/poses/s01.parquet
    - results/poses/s02.parquet
    - results/split/guard.parquet
    - results/split/test.parquet
    - results/split/train.parquet
    - results/split/val.parquet
    - workflow/scripts/dataset_export.py
    - results/code/dataset_export.md5
    params:
    - config.yaml:
      - window.seconds
    outs:
    - results/dataset/data/train.parquet:
        persist: true
    - results/dataset/data/val.parquet:
        persist: true
    - results/dataset/data/test.parquet:
        persist: true
    - results/dataset/data/guard.parquet:
        persist: true
    - results/dataset/csv/train.csv:
        persist: true
    - results/dataset/csv/val.csv:
        persist: true
    - results/dataset/csv/test.csv:
        persist: true
    - results/dataset/csv/guard.csv:
        persist: true
    - results/dataset/site/site.json:
        persist: true
    - results/dataset/site/reference_locations.txt:
        persist: true
    - results/dataset/stats.json:
        persist: true
  features:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job features -- results/sfm/${item}/features.db  # deps 7b44749edee8'
      deps:
      - data/raw/reference/images
      - data/raw/sessions/${item}/images
      - data/raw/site.json
      - results/sfm/${item}/keyframes.parquet
      - workflow/scripts/sfm_features.py
      - results/code/sfm_features.md5
      params:
      - config.yaml:
        - keyframes.others
        - sfm.first_octave
        - sfm.max_num_features
      outs:
      - results/sfm/${item}/features.db:
          persist: true
  filter:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job filter -- results/filtered/${item}.parquet  # deps 1233566eb1ad'
      deps:
      - results/readings/${item}.parquet
      - workflow/scripts/dataset_filter.py
      - results/code/dataset_filter.md5
      params:
      - config.yaml:
        - filter.method
        - interpolate.max_gap_s
      outs:
      - results/filtered/${item}.parquet:
          persist: true
  fit:
    foreach:
    - centroid
    - gaussian_process
    - geometric
    - knn
    - random_forest
    do:
      cmd: 'visrssi run-job fit -- results/models/${item}/model.pt results/models/${item}/metrics.json
        results/models/${item}/timing.json results/models/${item}/predictions.parquet results/models/${item}/rec.csv
        results/models/${item}/settings.json  # deps c2547ecb03e8'
      deps:
      - data/raw/site.json
      - results/normalized/norm.json
      - results/normalized/test.parquet
      - results/normalized/train.parquet
      - results/normalized/val.parquet
      - workflow/scripts/models_train.py
      - results/code/models_train.md5
      params:
      - config.yaml:
        - align.max_speed_m_s
        - filter.method
        - interpolate
        - models.${item}
        - parse
        - track.enabled
        - track.motion_sd_m_per_sqrt_s
        - track.particles
        - train.seed
        - train.seeds
        - window
      outs:
      - results/models/${item}/model.pt:
          persist: true
      - results/models/${item}/timing.json:
          persist: true
      - results/models/${item}/predictions.parquet:
          persist: true
      - results/models/${item}/settings.json:
          persist: true
      metrics:
      - results/models/${item}/metrics.json:
          persist: true
      plots:
      - results/models/${item}/rec.csv:
          persist: true
  interpolate:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job interpolate -- results/filled/${item}.parquet results/interpolate/${item}.json  #
        deps 854bb03b9b0e'
      deps:
      - results/windows/${item}.parquet
      - workflow/scripts/dataset_interpolate.py
      - results/code/dataset_interpolate.md5
      params:
      - config.yaml:
        - interpolate.max_gap_s
      outs:
      - results/filled/${item}.parquet:
          persist: true
      - results/interpolate/${item}.json:
          persist: true
  keyframes:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job keyframes -- results/sfm/${item}/keyframes.parquet  # deps f7b7726779e9'
      deps:
      - data/raw/sessions/${item}/images
      - data/raw/site.json
      - results/images/${item}.parquet
      - workflow/scripts/sfm_keyframes.py
      - results/code/sfm_keyframes.md5
      params:
      - config.yaml:
        - keyframes.interval_s
        - keyframes.select
      outs:
      - results/sfm/${item}/keyframes.parquet:
          persist: true
  map:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job map -- results/sfm/${item}/sparse results/sfm/${item}/map.json  # deps 17271b179f2e'
      deps:
      - data/raw/reference/locations.txt
      - data/raw/site.json
      - results/sfm/${item}/database.db
      - results/sfm/${item}/keyframes.parquet
      - workflow/scripts/sfm_map.py
      - results/code/sfm_map.md5
      params:
      - config.yaml:
        - align.max_error_m
        - align.max_outlier_fraction
        - align.max_speed_m_s
        - align.min_common_images
        - align.planar_prior
        - keyframes.others
        - poses.max_gap_s
        - sfm.chunk_images
        - sfm.chunk_overlap
        - sfm.deterministic
        - sfm.global_above
        - sfm.mapper
      outs:
      - results/sfm/${item}/sparse:
          persist: true
      - results/sfm/${item}/map.json:
          persist: true
  match:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job match -- results/sfm/${item}/database.db results/sfm/${item}/pairs.txt  #
        deps 4683e242b934'
      deps:
      - results/sfm/${item}/features.db
      - results/sfm/${item}/keyframes.parquet
      - workflow/scripts/sfm_match.py
      - results/code/sfm_match.md5
      params:
      - config.yaml:
        - keyframes.others
        - sfm.loop_pairs
        - sfm.matcher
        - sfm.overlap
        - sfm.reference_pairs
        - sfm.vocabulary_words
      outs:
      - results/sfm/${item}/database.db:
          persist: true
      - results/sfm/${item}/pairs.txt:
          persist: true
  normalize:
    cmd: 'visrssi run-job normalize -- results/normalized/train.parquet results/normalized/val.parquet
      results/normalized/test.parquet results/normalized/norm.json  # deps f20d0aaa33cc'
    deps:
    - results/split/test.parquet
    - results/split/train.parquet
    - results/split/val.parquet
    - workflow/scripts/dataset_normalize.py
    - results/code/dataset_normalize.md5
    outs:
    - results/normalized/train.parquet:
        persist: true
    - results/normalized/val.parquet:
        persist: true
    - results/normalized/test.parquet:
        persist: true
    - results/normalized/norm.json:
        persist: true
  parse:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job parse -- results/readings/${item}.parquet results/quarantine/${item}.parquet
        results/images/${item}.parquet results/parse/${item}.json  # deps afa5914937e4'
      deps:
      - data/raw/sessions/${item}/payloads.jsonl
      - data/raw/sessions/${item}/session.json
      - data/raw/site.json
      - workflow/scripts/parse.py
      - results/code/parse.md5
      params:
      - config.yaml:
        - parse.rssi_max_dbm
        - parse.rssi_min_dbm
        - parse.session_slack_s
      outs:
      - results/readings/${item}.parquet:
          persist: true
      - results/quarantine/${item}.parquet:
          persist: true
      - results/images/${item}.parquet:
          persist: true
      - results/parse/${item}.json:
          persist: true
  poses:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job poses -- results/poses/${item}.parquet  # deps b8b4c13aae3f'
      deps:
      - results/sfm/${item}/aligned
      - results/sfm/${item}/keyframes.parquet
      - results/sfm/${item}/map.json
      - results/sfm/${item}/sparse
      - workflow/scripts/sfm_poses.py
      - results/code/sfm_poses.md5
      params:
      - config.yaml:
        - align.max_error_m
        - align.max_speed_m_s
        - poses.max_gap_s
        - window.seconds
      outs:
      - results/poses/${item}.parquet:
          persist: true
  report_ablation:
    cmd: 'visrssi run-job report_ablation -- results/report/ablation.csv results/report/ablation.md results/report/ablation.png  #
      deps f454ad2fd489'
    deps:
    - results/ablation/train_25/metrics.json
    - results/ablation/train_50/metrics.json
    - results/ablation/train_75/metrics.json
    - results/models/per_gateway_lstm/metrics.json
    - workflow/scripts/report_ablation.py
    - results/code/report_ablation.md5
    outs:
    - results/report/ablation.csv:
        persist: true
    - results/report/ablation.md:
        persist: true
    - results/report/ablation.png:
        persist: true
  report_audit:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job report_audit -- results/report/audit/${item}.png  # deps 011461d7662d'
      deps:
      - results/sfm/${item}/audit.json
      - results/sfm/${item}/audit.parquet
      - workflow/scripts/report_audit.py
      - results/code/report_audit.md5
      outs:
      - results/report/audit/${item}.png:
          persist: true
  report_filters:
    cmd: 'visrssi run-job report_filters -- results/report/filters.csv results/report/filters.md results/report/filters.png  #
      deps 27e90bb969b5'
    deps:
    - data/raw/site.json
    - data/raw/truth/rssi/s01.parquet
    - data/raw/truth/rssi/s02.parquet
    - results/readings/s01.parquet
    - results/readings/s02.parquet
    - workflow/scripts/report_filters.py
    - results/code/report_filters.md5
    params:
    - config.yaml:
      - filter.causal
      - filter.fourier
      - filter.grey
      - filter.kalman
      - filter.moving_average
      - filter.particle
      - interpolate.max_gap_s
    outs:
    - results/report/filters.csv:
        persist: true
    - results/report/filters.md:
        persist: true
    - results/report/filters.png:
        persist: true
  report_models:
    cmd: 'visrssi run-job report_models -- results/report/models.csv results/report/models.md results/report/rec_curves.png  #
      deps a0da56a36951'
    deps:
    - results/models/bigru/metrics.json
    - results/models/bigru/rec.csv
    - results/models/bilstm/metrics.json
    - results/models/bilstm/rec.csv
    - results/models/centroid/metrics.json
    - results/models/centroid/rec.csv
    - results/models/gaussian_process/metrics.json
    - results/models/gaussian_process/rec.csv
    - results/models/geometric/metrics.json
    - results/models/geometric/rec.csv
    - results/models/gru/metrics.json
    - results/models/gru/rec.csv
    - results/models/knn/metrics.json
    - results/models/knn/rec.csv
    - results/models/lstm/metrics.json
    - results/models/lstm/rec.csv
    - results/models/mlp/metrics.json
    - results/models/mlp/rec.csv
    - results/models/per_gateway_lstm/metrics.json
    - results/models/per_gateway_lstm/rec.csv
    - results/models/random_forest/metrics.json
    - results/models/random_forest/rec.csv
    - results/models/rnn/metrics.json
    - results/models/rnn/rec.csv
    - results/models/transformer/metrics.json
    - results/models/transformer/rec.csv
    - workflow/scripts/report_models.py
    - results/code/report_models.md5
    params:
    - config.yaml:
      - models
    outs:
    - results/report/models.csv:
        persist: true
    - results/report/models.md:
        persist: true
    - results/report/rec_curves.png:
        persist: true
  report_training_size:
    cmd: 'visrssi run-job report_training_size -- results/report/training_size.rst  # deps 248e344007de'
    deps:
    - results/dataset/split.json
    - results/report/ablation.csv
    - results/report/models.csv
    - workflow/scripts/report_training_size.py
    - results/code/report_training_size.md5
    outs:
    - results/report/training_size.rst:
        persist: true
  report_trajectory:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job report_trajectory -- results/report/trajectories/${item}.png  # deps 3496b03a94bd'
      deps:
      - data/raw/reference/locations.txt
      - data/raw/site.json
      - data/raw/truth/${item}.parquet
      - results/poses/${item}.parquet
      - workflow/scripts/report_trajectory.py
      - results/code/report_trajectory.md5
      params:
      - config.yaml:
        - poses.max_gap_s
      outs:
      - results/report/trajectories/${item}.png:
          persist: true
  split:
    cmd: 'visrssi run-job split -- results/split/train.parquet results/split/val.parquet results/split/test.parquet
      results/split/guard.parquet results/dataset/split.json  # deps 17ff86d207ae'
    deps:
    - results/filled/s01.parquet
    - results/filled/s02.parquet
    - workflow/scripts/dataset_split.py
    - results/code/dataset_split.md5
    params:
    - config.yaml:
      - split.block_s
      - split.blocks
      - split.fractions
      - split.guard_s
      - split.method
      - split.seed
    outs:
    - results/split/train.parquet:
        persist: true
    - results/split/val.parquet:
        persist: true
    - results/split/test.parquet:
        persist: true
    - results/split/guard.parquet:
        persist: true
    - results/dataset/split.json:
        persist: true
  survey:
    cmd: 'visrssi run-job survey -- results/survey/cell_errors.csv results/survey/waypoints.csv results/report/cell_errors.png
      results/report/waypoints.png  # deps 53fca0137595'
    deps:
    - data/raw/site.json
    - results/dataset/coverage.csv
    - results/models/bigru/predictions.parquet
    - results/models/bilstm/predictions.parquet
    - results/models/centroid/predictions.parquet
    - results/models/gaussian_process/predictions.parquet
    - results/models/geometric/predictions.parquet
    - results/models/gru/predictions.parquet
    - results/models/knn/predictions.parquet
    - results/models/lstm/predictions.parquet
    - results/models/mlp/predictions.parquet
    - results/models/per_gateway_lstm/predictions.parquet
    - results/models/random_forest/predictions.parquet
    - results/models/rnn/predictions.parquet
    - results/models/transformer/predictions.parquet
    - results/report/models.csv
    - workflow/scripts/survey_waypoints.py
    - results/code/survey_waypoints.md5
    outs:
    - results/survey/cell_errors.csv:
        persist: true
    - results/survey/waypoints.csv:
        persist: true
    - results/report/cell_errors.png:
        persist: true
    - results/report/waypoints.png:
        persist: true
  train:
    foreach:
    - bigru
    - bilstm
    - gru
    - lstm
    - mlp
    - per_gateway_lstm
    - rnn
    - transformer
    do:
      cmd: 'visrssi run-job train -- results/models/${item}/model.pt results/models/${item}/metrics.json
        results/models/${item}/timing.json results/models/${item}/predictions.parquet results/models/${item}/rec.csv
        results/models/${item}/settings.json  # deps c2547ecb03e8'
      deps:
      - data/raw/site.json
      - results/normalized/norm.json
      - results/normalized/test.parquet
      - results/normalized/train.parquet
      - results/normalized/val.parquet
      - workflow/scripts/models_train.py
      - results/code/models_train.md5
      params:
      - config.yaml:
        - align.max_speed_m_s
        - filter.method
        - interpolate
        - models.${item}
        - parse
        - pretrain.enabled
        - source
        - track.enabled
        - track.motion_sd_m_per_sqrt_s
        - track.particles
        - train.augment
        - train.batch_size
        - train.lr_halve_every
        - train.max_epochs
        - train.patience
        - train.search
        - train.seed
        - train.seeds
        - train.time_budget_s
        - train.val_smoothing
        - window
      outs:
      - results/models/${item}/model.pt:
          persist: true
      - results/models/${item}/timing.json:
          persist: true
      - results/models/${item}/predictions.parquet:
          persist: true
      - results/models/${item}/settings.json:
          persist: true
      metrics:
      - results/models/${item}/metrics.json:
          persist: true
      plots:
      - results/models/${item}/rec.csv:
          persist: true
  twin_session:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job twin_session -- data/raw/sessions/${item}/session.json data/raw/sessions/${item}/payloads.jsonl
        data/raw/sessions/${item}/images data/raw/truth/${item}.parquet data/raw/truth/rssi/${item}.parquet
        data/raw/truth/changes/${item}.json  # deps bd94964f53cf'
      deps:
      - workflow/scripts/twin_session.py
      - results/code/twin_session.md5
      params:
      - config.yaml:
        - twin.camera_hz
        - twin.duration_s
        - twin.render
        - twin.seed
        - twin.world
      outs:
      - data/raw/sessions/${item}/session.json:
          persist: true
      - data/raw/sessions/${item}/payloads.jsonl:
          persist: true
      - data/raw/sessions/${item}/images:
          persist: true
      - data/raw/truth/${item}.parquet:
          persist: true
      - data/raw/truth/rssi/${item}.parquet:
          persist: true
      - data/raw/truth/changes/${item}.json:
          persist: true
  twin_site:
    cmd: 'visrssi run-job twin_site -- data/raw/site.json data/raw/reference/images data/raw/reference/locations.txt  #
      deps 8aa7dfd492fa'
    deps:
    - workflow/scripts/twin_site.py
    - results/code/twin_site.md5
    params:
    - config.yaml:
      - twin.seed
      - twin.world
    outs:
    - data/raw/site.json:
        persist: true
    - data/raw/reference/images:
        persist: true
    - data/raw/reference/locations.txt:
        persist: true
  window:
    foreach:
    - s01
    - s02
    do:
      cmd: 'visrssi run-job window -- results/windows/${item}.parquet  # deps b228841a2855'
      deps:
      - data/raw/site.json
      - results/filtered/${item}.parquet
      - results/poses/${item}.parquet
      - workflow/scripts/dataset_window.py
      - results/code/dataset_window.md5
      params:
      - config.yaml:
        - interpolate.max_gap_s
        - window.agg
        - window.seconds
      outs:
      - results/windows/${item}.parquet:
          persist: true
  code_digests:
    cmd: visrssi code-digests
    deps:
    - src/visrssi
    - workflow/scripts
    outs:
    - results/code/dataset_card.md5
    - results/code/dataset_export.md5
    - results/code/dataset_filter.md5
    - results/code/dataset_interpolate.md5
    - results/code/dataset_normalize.md5
    - results/code/dataset_plots.md5
    - results/code/dataset_split.md5
    - results/code/dataset_window.md5
    - results/code/models_train.md5
    - results/code/parse.md5
    - results/code/pretrain_fit.md5
    - results/code/pretrain_sample.md5
    - results/code/report_ablation.md5
    - results/code/report_audit.md5
    - results/code/report_filters.md5
    - results/code/report_models.md5
    - results/code/report_training_size.md5
    - results/code/report_trajectory.md5
    - results/code/sfm_align.md5
    - results/code/sfm_audit.md5
    - results/code/sfm_features.md5
    - results/code/sfm_keyframes.md5
    - results/code/sfm_map.md5
    - results/code/sfm_map_chunk.md5
    - results/code/sfm_match.md5
    - results/code/sfm_poses.md5
    - results/code/survey_coverage.md5
    - results/code/survey_drift.md5
    - results/code/survey_waypoints.md5
    - results/code/twin_session.md5
    - results/code/twin_site.md5
  sessions_in_step:
    cmd: visrssi dvc-sync --check
    params:
    - config.yaml:
      - twin.sessions
plots:
- results/ablation/train_25/rec.csv:
    x: error_m
    y: fraction
- results/ablation/train_50/rec.csv:
    x: error_m
    y: fraction
- results/ablation/train_75/rec.csv:
    x: error_m
    y: fraction
- results/models/bigru/rec.csv:
    x: error_m
    y: fraction
- results/models/bilstm/rec.csv:
    x: error_m
    y: fraction
- results/models/centroid/rec.csv:
    x: error_m
    y: fraction
- results/models/gaussian_process/rec.csv:
    x: error_m
    y: fraction
- results/models/geometric/rec.csv:
    x: error_m
    y: fraction
- results/models/gru/rec.csv:
    x: error_m
    y: fraction
- results/models/knn/rec.csv:
    x: error_m
    y: fraction
- results/models/lstm/rec.csv:
    x: error_m
    y: fraction
- results/models/mlp/rec.csv:
    x: error_m
    y: fraction
- results/models/per_gateway_lstm/rec.csv:
    x: error_m
    y: fraction
- results/models/random_forest/rec.csv:
    x: error_m
    y: fraction
- results/models/rnn/rec.csv:
    x: error_m
    y: fraction
- results/models/transformer/rec.csv:
    x: error_m
    y: fraction
