"""K-nearest-neighbour fingerprint regression on scipy's cKDTree, with k chosen on validation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass
class KNNRegressor:
    """Predicts the mean position of the k training fingerprints nearest in RSSI space."""

    fingerprints: np.ndarray  # (samples, features)
    positions: np.ndarray  # (samples, 2)
    k: int = 1
    weights: str = "uniform"  # or "distance": inverse-distance weighting

    def __post_init__(self):
        self.tree = cKDTree(self.fingerprints)

    def _neighbour_positions(self, queries: np.ndarray, k: int):
        k = min(k, len(self.fingerprints))
        distances, index = self.tree.query(queries, k=k)
        return distances.reshape(len(queries), k), self.positions[index.reshape(len(queries), k)]

    def _average(self, distances: np.ndarray, neighbours: np.ndarray) -> np.ndarray:
        """Cumulative averages: row j of the result is the prediction with k = j + 1."""
        if self.weights == "distance":
            w = 1.0 / np.maximum(distances, 1e-9)
        else:
            w = np.ones_like(distances)
        weighted = np.cumsum(w[:, :, None] * neighbours, axis=1)
        return weighted / np.cumsum(w, axis=1)[:, :, None]

    def predict(self, queries: np.ndarray) -> np.ndarray:
        distances, neighbours = self._neighbour_positions(queries, self.k)
        return self._average(distances, neighbours)[:, -1].astype(np.float32)

    def choose_k(self, queries: np.ndarray, positions: np.ndarray, candidates: list[int]) -> dict[int, float]:
        """Set k to the candidate with the lowest mean validation error; return every candidate's."""
        candidates = sorted({min(k, len(self.fingerprints)) for k in candidates})
        distances, neighbours = self._neighbour_positions(queries, candidates[-1])
        by_k = self._average(distances, neighbours)
        errors = {k: float(np.linalg.norm(by_k[:, k - 1] - positions, axis=1).mean()) for k in candidates}
        self.k = min(errors, key=lambda k: (errors[k], k))
        return errors
