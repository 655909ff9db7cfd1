"""A toy radio world for the model tests: a random walk heard by 5 gateways through path loss."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

GATEWAYS = np.array([[0.0, 0.0, 2.5], [16.0, 0.0, 2.5], [16.0, 10.0, 2.5], [0.0, 10.0, 2.5], [8.0, 5.0, 2.5]])
NAMES = [f"gw{i}" for i in range(1, 6)]


def walk(rng: np.random.Generator, seconds: int) -> np.ndarray:
    """A smooth 0.4 m/s walk bouncing inside the 16 x 10 m room."""
    heading = np.cumsum(rng.normal(0, 0.3, seconds))
    steps = 0.4 * np.stack([np.cos(heading), np.sin(heading)], axis=1)
    position = np.cumsum(steps, axis=0) + [8.0, 5.0]
    # Fold the walk back into the room (a reflection at each wall).
    for axis, size in enumerate((16.0, 10.0)):
        position[:, axis] = size - np.abs(np.mod(position[:, axis], 2 * size) - size)
    return position


def rssi_dbm(rng: np.random.Generator, position: np.ndarray, noise_db: float = 2.0) -> np.ndarray:
    slant = np.linalg.norm(np.c_[position, np.ones(len(position))][:, None, :] - GATEWAYS[None], axis=2)
    return -59.0 - 20.0 * np.log10(slant) + rng.normal(0, noise_db, slant.shape)


def toy_splits(seed: int = 0, segments: int = 6, seconds: int = 120, noise_db: float = 2.0):
    """train/val/test tables in the dataset contract (z-scored rssi_<gw>), plus norm.json content."""
    rng = np.random.default_rng(seed)
    tables = []
    for segment in range(segments):
        position = walk(rng, seconds)
        table = pd.DataFrame({"session": f"s{segment // 3 + 1:02d}", "beacon": "AC233FA03208",
                              "t": (np.arange(seconds) + 1000 * segment) * 1_000_000_000, "segment": segment,
                              "x": position[:, 0].astype(np.float32), "y": position[:, 1].astype(np.float32)})
        for name, column in zip(NAMES, rssi_dbm(rng, position, noise_db).T):
            table[f"rssi_{name}"] = column
        tables.append(table)
    train = pd.concat(tables[: segments - 2], ignore_index=True)
    mean = {f"rssi_{n}": float(train[f"rssi_{n}"].mean()) for n in NAMES}
    std = {f"rssi_{n}": float(train[f"rssi_{n}"].std()) for n in NAMES}
    splits = {"train": train, "val": tables[-2], "test": tables[-1]}
    for table in splits.values():
        for column in mean:
            table[column] = ((table[column] - mean[column]) / std[column]).astype(np.float32)
    return splits, {"columns": list(mean), "mean": mean, "std": std}


def write_toy_dataset(folder, **kwargs) -> dict:
    """Write the toy splits, norm.json and a site.json with positions; return the paths."""
    splits, norm = toy_splits(**kwargs)
    paths = {name: folder / f"{name}.parquet" for name in splits}
    for name, table in splits.items():
        table.to_parquet(paths[name], index=False)
    paths["norm"] = folder / "norm.json"
    paths["norm"].write_text(json.dumps(norm))
    paths["site"] = folder / "site.json"
    paths["site"].write_text(json.dumps({"site": "toy", "gateways": [
        {"mac": f"AC233FC001{i:02X}", "name": n, "position": list(g)} for i, (n, g) in enumerate(zip(NAMES, GATEWAYS))]}))
    return paths
