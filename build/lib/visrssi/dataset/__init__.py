"""The dataset chain: readings and poses -> windows -> filled -> split -> normalised tables.

One module per step (window, interpolate, split, normalize, export, plots); docs/dataset.md
describes the artifacts and the choices behind them.
"""
