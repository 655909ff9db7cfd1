# A radio-only tiny twin labelled with its true poses, for the tests whose subject is the workflow's
# bookkeeping (which jobs a change reruns, what DVC records, a session added or removed), not SfM:
# no image is rendered and no SfM job runs, so a build costs about a quarter of tests/configs/tiny.yaml's.
# Three models, so that slimming the list to two still changes the report.
source: twin
twin:
  seed: 3
  sessions: 2
  duration_s: 60.0
  render: false
poses:
  source: truth
# Two 60-s sessions are 12 of the recommended 10-s blocks, too few to deal 0.7 / 0.15 / 0.15.
split:
  method: sequential
train:
  max_epochs: 2
models:
  rnn: {enabled: false}
  gru: {enabled: false}
  lstm: {enabled: false}
  bigru: {enabled: false}
  bilstm: {enabled: false}
  per_gateway_lstm: {enabled: false}
  transformer: {enabled: false}
  gaussian_process: {enabled: false}
  random_forest: {enabled: false}
evaluate:
  ablation_model: mlp
  ablation_percents: [50, 100]
