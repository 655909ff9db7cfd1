"""Comparison tables and plots over the trained models."""
