"""Structure-from-Motion labels: keyframes, features, matching, mapping, Sim3 alignment, poses, audit.

One module per step (hloc-style). Each step is a function that takes paths and the dotted config
keys it reads (`settings`, as `visrssi.core.config.select` returns them), so the workflow rule, the
tests and the benchmark call exactly the same code.
"""
