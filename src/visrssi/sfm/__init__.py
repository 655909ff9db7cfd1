"""Structure-from-Motion labels: keyframes, features, matching, mapping, Sim3 alignment, poses, audit.

One module per step (hloc-style). Each step's `main` takes paths and its frozen settings object
(`sfm/settings.py`, built from the keys its rule selects), so the workflow rule, the tests and the
benchmark call exactly the same code.
"""
