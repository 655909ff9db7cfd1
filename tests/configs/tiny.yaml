# The tiny twin the end-to-end tests build: small enough for CI, large enough to exercise every stage.
source: twin
twin:
  seed: 3
  sessions: 2
  duration_s: 60.0
# Two 60-s sessions are 12 of the recommended 10-s blocks, too few to deal 0.7 / 0.15 / 0.15.
split:
  method: sequential
train:
  max_epochs: 2
