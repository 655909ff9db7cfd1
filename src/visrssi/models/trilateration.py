"""A baseline without training: log-distance ranging to each gateway, then trilateration.

RSSI (dBm) = P0 - 10 n log10(d)  =>  d = 10 ** ((P0 - RSSI) / (10 n)), with P0 the RSSI at 1 m and
n the path-loss exponent. The slant range is reduced to the floor plane with the known height
difference between the gateways and the beacon.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visrssi.models.settings import GeometricSettings


@dataclass(frozen=True)
class GeometricLocaliser:
    gateway_xyz: np.ndarray  # (gateways, 3) metres, site.json order
    rssi_at_1m_dbm: float = -59.0
    path_loss_exponent: float = 2.0
    beacon_height_m: float = 1.0
    method: str = "weighted_centroid"  # or "least_squares"

    @classmethod
    def from_settings(cls, gateway_xyz: np.ndarray, settings: GeometricSettings) -> GeometricLocaliser:
        return cls(gateway_xyz, settings.rssi_at_1m_dbm, settings.path_loss_exponent, settings.beacon_height_m,
                   settings.method)

    def floor_ranges(self, rssi_dbm: np.ndarray) -> np.ndarray:
        """(samples, gateways) dBm -> horizontal distance to each gateway in metres."""
        slant = 10.0 ** ((self.rssi_at_1m_dbm - rssi_dbm) / (10.0 * self.path_loss_exponent))
        height = self.gateway_xyz[:, 2] - self.beacon_height_m
        return np.sqrt(np.maximum(slant**2 - height**2, 0.0))

    def predict(self, rssi_dbm: np.ndarray) -> np.ndarray:
        ranges = self.floor_ranges(rssi_dbm.astype(np.float64))
        # Near gateways are ranged more precisely (the error of d grows with d), so weight by 1/d^2.
        weights = 1.0 / np.maximum(ranges, 0.5) ** 2
        centroid = weights @ self.gateway_xyz[:, :2] / weights.sum(axis=1, keepdims=True)
        if self.method == "weighted_centroid":
            return self._inside_site(centroid)
        return self._inside_site(self._trilaterate(ranges, weights, centroid))

    def _trilaterate(self, ranges: np.ndarray, weights: np.ndarray, fallback: np.ndarray) -> np.ndarray:
        """Weighted linear least squares: subtract the nearest gateway's circle from the others'.

        |p - g_i|^2 - |p - g_r|^2 = d_i^2 - d_r^2 is linear in p:
        2 (g_r - g_i) . p = d_i^2 - d_r^2 - |g_i|^2 + |g_r|^2.
        """
        g = self.gateway_xyz[:, :2]
        reference = np.argmin(ranges, axis=1)
        g_ref = g[reference]  # (samples, 2)
        d_ref = ranges[np.arange(len(ranges)), reference]
        a = 2.0 * (g_ref[:, None, :] - g[None, :, :])  # (samples, gateways, 2)
        b = ranges**2 - d_ref[:, None] ** 2 - (g**2).sum(axis=1)[None, :] + (g_ref**2).sum(axis=1)[:, None]
        aw = a * weights[:, :, None]
        normal = np.einsum("sgi,sgj->sij", aw, a)
        rhs = np.einsum("sgi,sg->si", aw, b)
        solvable = np.abs(np.linalg.det(normal)) > 1e-9
        solution = fallback.copy()
        solution[solvable] = np.linalg.solve(normal[solvable], rhs[solvable][:, :, None])[:, :, 0]
        return solution

    def _inside_site(self, positions: np.ndarray) -> np.ndarray:
        """Clip to the gateways' bounding box: gateways hang on the site's outer walls."""
        low, high = self.gateway_xyz[:, :2].min(axis=0), self.gateway_xyz[:, :2].max(axis=0)
        return np.clip(positions, low, high).astype(np.float32)
