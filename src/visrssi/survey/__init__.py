"""What a surveyor needs to know about a dataset: coverage on the floor plan, where the models fail,
and where to drive next (docs/coverage.md)."""
