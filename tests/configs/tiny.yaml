# The tiny twin the end-to-end tests build: small enough for CI, large enough to exercise every stage.
source: twin
twin:
  seed: 3
  sessions: 2
  duration_s: 60.0
train:
  max_epochs: 2
