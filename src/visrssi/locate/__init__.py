"""Localise beacons with a trained model: offline (`visrssi locate`), live beside the collector, exported."""
