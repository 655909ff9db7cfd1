"""Fit the twin's radio model, per gateway, to a recording's labelled training windows.

Per gateway g and window i (only cells the gateway measured, never interpolated ones):

    rssi_i = P1m_g - 10 n_g log10(d_i) - L_g walls_i + s_g(x_i, y_i) + e_i

with d_i the 3-D distance from the beacon (at `beacon_height_m` over the window's label) to the
gateway and walls_i the number of the site world's wall boxes the floor ray crosses (the count the
twin's COST-231 map sums). P1m, n and L come from scipy's bounded least squares; the residuals are
then split by a Gaussian process (scikit-learn) over the floor with an exponential kernel, which is
Gudmundson's shadowing correlation, plus white noise: the kernel's variance is the shadowing
spread, its length the decorrelation distance, the white noise the fast fading left in a window.
The process's posterior mean on the twin's shadowing grid is the radio map, the pretraining source
`gaussian_process` uses (the `path_loss` source draws a fresh field with the fitted spread instead).
Only the train split is read: val and test stay unseen.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy.optimize import least_squares
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

from visrssi.contract.site import load_site
from visrssi.dataset.contract import flag_columns, rssi_columns
from visrssi.dataset.io import write_json, write_table
from visrssi.pretrain.settings import PretrainFitSettings
from visrssi.pretrain.site_world import site_world
from visrssi.twin.radio import SHADOW_GRID_M
from visrssi.twin.world import World

log = logging.getLogger(__name__)

EXPONENT_BOUNDS = (1.0, 6.0)
WALL_LOSS_BOUNDS_DB = (0.0, 30.0)
MIN_WINDOWS = 20


class RadioFitError(ValueError):
    """The radio model cannot be fitted; the message names the gateway and what to do."""


@dataclass(frozen=True)
class GatewayFit:
    name: str
    windows: int
    rssi_1m_dbm: float
    path_loss_exponent: float
    wall_loss_db: float
    shadowing_sd_db: float
    shadowing_decorrelation_m: float
    fading_sd_db: float
    path_loss_residual_sd_db: float  # after the path-loss fit alone
    map_residual_sd_db: float  # after the path-loss fit plus the radio map's mean


def geometry(world: World, gateway: int, xy: np.ndarray, beacon_height_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Per floor point [N, 2]: the 3-D distance to the gateway (m) and the wall boxes the ray crosses."""
    position = world.gateways[gateway].position
    d = np.sqrt(((xy - position[:2]) ** 2).sum(axis=1) + (beacon_height_m - position[2]) ** 2)
    walls = world.wall_crossings(xy, np.broadcast_to(position[:2], xy.shape)).sum(axis=1)
    return np.maximum(d, 0.1), walls.astype(float)


def path_loss(params: np.ndarray, d: np.ndarray, walls: np.ndarray) -> np.ndarray:
    p1m, exponent, wall_loss = params
    return p1m - 10.0 * exponent * np.log10(d) - wall_loss * walls


def fit_gateway(name: str, rssi: np.ndarray, xy: np.ndarray, d: np.ndarray, walls: np.ndarray,
                gp_samples: int, seed: int) -> tuple[GatewayFit, GaussianProcessRegressor]:
    """One gateway's path loss (least squares) and the Gaussian process over its residuals."""
    if len(rssi) < MIN_WINDOWS:
        raise RadioFitError(f"gateway {name}: {len(rssi)} measured training windows, fewer than {MIN_WINDOWS}; "
                            "the radio fit needs the gateway heard across the floor (or disable pretrain)")
    start = np.array([float(np.median(rssi + 20.0 * np.log10(d))), 2.0, 3.0])
    lower, upper = [-150.0, EXPONENT_BOUNDS[0], WALL_LOSS_BOUNDS_DB[0]], [0.0, EXPONENT_BOUNDS[1], WALL_LOSS_BOUNDS_DB[1]]
    fitted = least_squares(lambda p: path_loss(p, d, walls) - rssi, np.clip(start, lower, upper),
                           bounds=(lower, upper))
    residual = rssi - path_loss(fitted.x, d, walls)
    rng = np.random.default_rng(seed)
    rows = np.sort(rng.choice(len(rssi), min(gp_samples, len(rssi)), replace=False))
    variance = float(residual.var())
    kernel = (ConstantKernel(max(variance / 2, 1e-2), (1e-3, 1e3)) * Matern(1.0, (0.1, 20.0), nu=0.5)
              + WhiteKernel(max(variance / 2, 1e-2), (1e-3, 1e3)))
    gp = GaussianProcessRegressor(kernel, normalize_y=False, random_state=seed).fit(xy[rows], residual[rows])
    shadow_kernel, white = gp.kernel_.k1, gp.kernel_.k2
    mapped = residual - gp.predict(xy)
    return GatewayFit(
        name=name, windows=len(rssi), rssi_1m_dbm=float(fitted.x[0]), path_loss_exponent=float(fitted.x[1]),
        wall_loss_db=float(fitted.x[2]), shadowing_sd_db=float(np.sqrt(shadow_kernel.k1.constant_value)),
        shadowing_decorrelation_m=float(shadow_kernel.k2.length_scale),
        fading_sd_db=float(np.sqrt(white.noise_level)), path_loss_residual_sd_db=float(residual.std()),
        map_residual_sd_db=float(mapped.std()),
    ), gp


def shadow_grid(world: World) -> np.ndarray:
    """The twin's shadowing grid points [nx * ny, 2] (radio.shadowing_field's shape, SHADOW_GRID_M)."""
    nx = int(round(world.width / SHADOW_GRID_M)) + 1
    ny = int(round(world.depth / SHADOW_GRID_M)) + 1
    gx, gy = np.meshgrid(np.arange(nx) * SHADOW_GRID_M, np.arange(ny) * SHADOW_GRID_M, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel()])


def fit(train: pd.DataFrame, world: World, beacon_height_m: float, gp_samples: int,
        seed: int) -> tuple[list[GatewayFit], pd.DataFrame]:
    """Every gateway's fit on the (dBm, unnormalised) training windows, and the radio map: one row
    per gateway and shadowing-grid point with the process's mean residual (dB)."""
    xy_all = train[["x", "y"]].to_numpy(np.float64)
    grid = shadow_grid(world)
    fits, maps = [], []
    for g, gateway in enumerate(world.gateways):
        column = rssi_columns([gateway.name])[0]
        measured = ~train[flag_columns([column])[0]].to_numpy(bool)  # interpolated cells are no measurement
        rssi = train[column].to_numpy(np.float64)[measured]
        xy = xy_all[measured]
        d, walls = geometry(world, g, xy, beacon_height_m)
        gateway_fit, gp = fit_gateway(gateway.name, rssi, xy, d, walls, gp_samples, seed + g)
        log.info("%s", gateway_fit)
        fits.append(gateway_fit)
        maps.append(pd.DataFrame({"gateway": gateway.name, "x": grid[:, 0], "y": grid[:, 1],
                                  "shadow_db": gp.predict(grid).astype(np.float32)}))
    return fits, pd.concat(maps, ignore_index=True)


def main(train: str, site: str, fit_path: str, map_path: str, settings: PretrainFitSettings) -> None:
    """The fit stage: radio_fit.json (each gateway's fitted values and residuals) and the radio map."""
    world = site_world(load_site(site), settings.beacon_height_m, advertising_interval_ms=100.0)
    table = pd.read_parquet(train)
    fits, radio_map = fit(table, world, settings.beacon_height_m, settings.map_max_samples, settings.seed)
    write_json({"source": "train split", "windows": len(table), "beacon_height_m": settings.beacon_height_m,
                "model": "rssi = rssi_1m_dbm - 10 path_loss_exponent log10(d) - wall_loss_db walls + shadowing "
                         "+ fading (pretrain/radio_fit.py)",
                "gateways": [{k: round(v, 4) if isinstance(v, float) else v for k, v in asdict(f).items()}
                             for f in fits]}, fit_path)
    write_table(radio_map, map_path)
