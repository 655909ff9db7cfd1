# VisRSSI pipeline configuration. Validated against src/visrssi/config.schema.yaml
# (defaults are filled in from there). DVC reads its params from this same file.

# Where the raw data comes from: `twin` generates it, `recorded` uses data/raw as provided.
source: twin

# Synthetic twin of the original site (only used when source: twin).
twin:
  seed: 7
  sessions: 2
  duration_s: 150
  camera_hz: 1.0
  world: office-160m2
  render: true

parse:
  rssi_min_dbm: -110
  rssi_max_dbm: 0
  session_slack_s: 5

keyframes:
  select: time
  interval_s: 1.0
  others: interpolate

sfm:
  max_num_features: 2048
  first_octave: 0
  matcher: sequential
  overlap: 10
  reference_pairs: 40
  loop_pairs: 2
  vocabulary_words: 1024
  mapper: auto
  global_above: 1000
  chunk_images: 300
  chunk_overlap: 50
  deterministic: true

align:
  min_common_images: 3
  max_error_m: 0.25
  max_outlier_fraction: 0.2
  max_speed_m_s: 1.0   # the recording platform's top speed: faster jumps split the track (docs/sfm.md)
  planar_prior: true   # a ground robot: the camera centres' plane is the floor (docs/sfm.md)

poses:
  source: sfm
  max_gap_s: 5

# RSSI filter per (gateway, beacon) series between parse and window (docs/filters.md).
filter:
  method: none   # none | kalman | moving_average | fourier | particle | grey
  causal: true
  kalman: {process_var_db2_per_s: 4.0, measurement_var_db2: 25.0}
  moving_average: {window_s: 3.0}
  fourier: {cutoff_hz: 0.2, order: 2, grid_hz: 4.0}
  particle: {particles: 500, process_sd_db_per_sqrt_s: 2.0, measurement_sd_db: 5.0, seed: 0}
  grey: {readings: 4, offset_db: 120}

window:
  seconds: 1
  agg: mean

interpolate:
  max_gap_s: 10

# Contiguous time blocks dealt so that the splits' label histograms match: a sequential cut of a few
# sessions puts val and test in the last stretch of the walk, where train has hardly been
# (split.json's train_coverage; docs/dataset.md). A block lasts the walked time over `blocks`, at
# least block_s: 10 s on the default run, minutes at volume, where 10-s blocks cut the sequence
# models' history (docs/measurements/models.md). Training rows within guard_s of a val or test
# row are the guard, which no model trains on.
split:
  method: bhattacharyya
  fractions: [0.7, 0.15, 0.15]
  block_s: 10
  blocks: 40
  guard_s: 2
  seed: 0

# Localisation models (docs/models.md lists every setting). Set `enabled: false` to skip one.
models:
  knn: {window_s: 1}
  centroid: {}   # the training labels' mean: the floor every model must beat (no settings)
  mlp: {window_s: 3, hidden: 128, fc_layers: 3}
  rnn: {window_s: 20, hidden: 64, fc_layers: 2}
  gru: {window_s: 15, hidden: 64, fc_layers: 2}
  lstm: {window_s: 20, hidden: 64, fc_layers: 2}
  bigru: {window_s: 20, hidden: 64, fc_layers: 2}
  bilstm: {window_s: 20, hidden: 64, fc_layers: 2}
  per_gateway_lstm: {window_s: 20, hidden: 128, fc_layers: 4, lr: 1.0e-3}
  transformer: {window_s: 20, d_model: 64, layers: 2}
  geometric: {method: weighted_centroid, path_loss_exponent: 2.5}
  gaussian_process: {window_s: 1, max_train_samples: 3000}   # Kolakowski 2021's models (scikit-learn)
  random_forest: {window_s: 1, trees: 100}

# Training stops by patience on val (deterministic); max_epochs is far enough not to cut a network
# that still learns, and the time budget is only a safety cap (docs/models.md, "Training").
# val_smoothing (a moving average of the val error over epochs) is off: it fixed the default run's
# lucky early epochs, and cost the recording 0.1 m (docs/measurements/models.md). The search is
# off: it costs `trials` trainings per model.
train:
  seed: 0
  seeds: 3   # trainings per model: the tables give their mean and spread, and their ensemble
  max_epochs: 200
  time_budget_s: 1800
  batch_size: 64
  lr_halve_every: 100
  patience: 8
  val_smoothing: 0
  augment: {receiver_dropout: 0, rssi_jitter_db: 0, time_shift_s: 0}
  search: {enabled: false, trials: 12}

# With source: recorded, each network first trains on windows sampled from a radio-only twin of
# the recorded site, its radio fitted per gateway to the training windows, its shadowing the
# fitted radio map (docs/models.md, "Pretraining on a twin of the recorded site"). The radio map
# beat the path-loss fit and training from scratch on the shared recording and on a twin
# (docs/measurements/models.md); a twin build ignores this block.
pretrain: {enabled: true, source: gaussian_process, walks: 8, walk_duration_s: 600, beacon_height_m: 1.0}

# Map-aware tracking over each model's estimates (walls and top speed); the model tables report
# it beside the raw error; `enabled` makes the live locator use it (docs/models.md).
track: {enabled: false, particles: 500, motion_sd_m_per_sqrt_s: 0.5}

evaluate:
  ablation_percents: [25, 50, 75, 100]
