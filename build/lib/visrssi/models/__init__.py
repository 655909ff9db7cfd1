"""Localisation models: sequence windows, the baselines, the networks, training and evaluation."""
