"""VisRSSI: a robot's walk through a building, turned into a labelled BLE fingerprint dataset."""

__version__ = "0.1.0"
