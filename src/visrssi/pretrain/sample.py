"""Windows sampled from a radio-only twin of a recorded site, with the radio fitted to the recording.

Each walk is the twin's own: its robot walks the site world's free floor (twin/trajectory.py), the
twin's radio model hears the beacon with the fitted per-gateway path loss, wall loss and shadowing
(twin/radio.py), and the dataset's window and interpolate steps turn what the gateways uploaded into
windows labelled with the beacon's position, exactly as for a session. The shadowing is a fresh
Gudmundson field with the fitted spread and decorrelation (`source: path_loss`) or the fitted radio
map (`source: gaussian_process`). The terms the fit folds into its white noise (drift, channel
offsets, the robot's body, interference) are off; the fitted fading is the twin's Rician fading with
the K that gives that spread, its mean loss given back to the 1 m power. The windows are z-scored
with the recording's norm.json (its training statistics), as every table a network reads.
"""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from visrssi.contract.site import Site, load_site
from visrssi.dataset import normalize
from visrssi.dataset.contract import write_dataset_table
from visrssi.dataset.io import read_json
from visrssi.dataset.interpolate import fill_session
from visrssi.dataset.window import window_session
from visrssi.pretrain.settings import PretrainSampleSettings
from visrssi.pretrain.site_world import site_world
from visrssi.twin.radio import SiteRadio, shadowing_field, simulate, site_radio, wall_loss_maps
from visrssi.twin.settings import WallLossSettings
from visrssi.twin.trajectory import walk
from visrssi.twin.world import World

log = logging.getLogger(__name__)

FIRST_WALK = np.datetime64("2026-01-01T00:00:00", "ns")
RICIAN_K_DB = (-30.0, 30.0)  # the twin's schema bounds


def _fading_db(k_db: float, normals: np.ndarray) -> np.ndarray:
    k = 10.0 ** (k_db / 10.0)
    h = np.sqrt(k / (k + 1)) + np.sqrt(0.5 / (k + 1)) * (normals[0] + 1j * normals[1])
    return 20.0 * np.log10(np.abs(h))  # as twin/radio.simulate draws it


def rician_k_db(fading_sd_db: float) -> tuple[float, float]:
    """The Rician K (dB) whose fading has spread `fading_sd_db` (the nearest bound beyond the range
    the twin's fading reaches), and that fading's mean (dB)."""
    normals = np.random.default_rng(0).standard_normal((2, 200_000))
    spread = lambda k_db: float(_fading_db(k_db, normals).std()) - fading_sd_db  # noqa: E731
    lo, hi = RICIAN_K_DB
    k_db = lo if spread(lo) <= 0 else hi if spread(hi) >= 0 else brentq(spread, lo, hi, xtol=1e-3)
    return float(k_db), float(_fading_db(k_db, normals).mean())


def fitted_radio(world: World, fit: dict, radio_map: pd.DataFrame, settings: PretrainSampleSettings,
                 seed: int) -> tuple[SiteRadio, object]:
    """The twin's site radio with the fitted gateways, and the radio settings `simulate` runs with."""
    gateways = fit["gateways"]
    fading = float(np.sqrt(np.mean([g["fading_sd_db"] ** 2 for g in gateways])))
    k_db, fading_mean_db = rician_k_db(fading)
    radio = replace(settings.radio, drift_sigma_db=0.0, channel_offset_sigma_db=0.0, heading_loss_db=0.0,
                    interference_noise_db=0.0, interference_loss=0.0, tx_power_spread_db=0.0,
                    rssi_1m_spread_db=0.0, rician_k_db=k_db, wall_loss_db=WallLossSettings(light=1.0, heavy=1.0))
    crossings = wall_loss_maps(world, radio)  # walls crossed: one loss per box, as the fit counts them
    base = site_radio(world, radio, seed)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5A3]))
    if settings.source == "gaussian_process":
        shape = base.shadow.shape[1:]
        shadow = np.stack([radio_map.loc[radio_map["gateway"] == g["name"], "shadow_db"].to_numpy().reshape(shape)
                           for g in gateways])
    else:
        shadow = np.concatenate([shadowing_field(rng, world.width, world.depth, g["shadowing_sd_db"],
                                                 g["shadowing_decorrelation_m"], 1) for g in gateways])
    site = replace(
        base, p1m=np.array([g["rssi_1m_dbm"] for g in gateways]) - fading_mean_db,
        exponent=np.array([g["path_loss_exponent"] for g in gateways]),
        wall_loss=crossings * np.array([g["wall_loss_db"] for g in gateways])[:, None, None],
        shadow=shadow, channel_offset=np.zeros_like(base.channel_offset), tx_offset=np.zeros_like(base.tx_offset))
    return site, radio


def walk_windows(world: World, site_radio_: SiteRadio, radio, recorded: Site, settings: PretrainSampleSettings,
                 index: int) -> pd.DataFrame:
    """One walk's filled windows, named `twin-<index>`, in the recording's gateways and beacon."""
    session = f"twin-{index + 1:02d}"
    robot_rng, radio_rng = (np.random.default_rng(s) for s in np.random.SeedSequence([settings.seed, index]).spawn(2))
    duration = float(settings.walk_duration_s)
    trajectory = walk(world, duration, replace(settings.robot, walk=settings.walk), robot_rng, settings.seed)
    receptions, uploads = simulate(world, site_radio_, radio, trajectory, duration, radio_rng)
    start = int((FIRST_WALK + np.timedelta64(index, "D")).astype(np.int64))
    gateway_macs = np.array([g.mac for g in recorded.gateways], dtype=object)
    readings = pd.DataFrame({
        "t": start + np.round(receptions.t_gateway * 1e9).astype(np.int64),
        "gateway": gateway_macs[receptions.gateway],
        "beacon": recorded.target_beacons[0],
        "rssi": receptions.rssi.astype(np.float64),
        "seq": receptions.upload + 1,
        "received_at": start + np.round(uploads.received_at[receptions.upload] * 1e9).astype(np.int64),
    })
    x, y, _ = trajectory.camera_at(trajectory.t)  # the beacon rides over this point (site_world)
    poses = pd.DataFrame({"t": start + np.round(trajectory.t * 1e9).astype(np.int64), "x": x, "y": y,
                          "registered": True})
    windows = window_session(readings, poses, recorded, session, settings.window)
    return fill_session(windows, settings.interpolate).table


def sample(recorded: Site, fit: dict, radio_map: pd.DataFrame, norm: dict,
           settings: PretrainSampleSettings) -> pd.DataFrame:
    """Every walk's windows, z-scored with the recording's `norm`, segments numbered across walks."""
    if settings.walk_duration_s <= 0 or settings.walks < 1:
        raise ValueError("pretrain.walks and pretrain.walk_duration_s must be positive")
    world = site_world(recorded, settings.beacon_height_m, settings.advertising_interval_ms)
    site_radio_, radio = fitted_radio(world, fit, radio_map, settings, settings.seed)
    tables, segments = [], 0
    for index in range(settings.walks):
        table = walk_windows(world, site_radio_, radio, recorded, settings, index)
        table["segment"] += segments
        segments = int(table["segment"].max()) + 1 if len(table) else segments
        log.info("%s: %d windows", f"twin-{index + 1:02d}", len(table))
        tables.append(table)
    return normalize.apply(pd.concat(tables, ignore_index=True), norm, "pretrain")


def main(site: str, fit_path: str, map_path: str, norm: str, output: str, settings: PretrainSampleSettings) -> None:
    """The sampling stage: the twin's windows, z-scored like the recording's, as a dataset table."""
    table = sample(load_site(site), read_json(fit_path), pd.read_parquet(map_path), read_json(norm), settings)
    log.info("%d windows in %d walks", len(table), settings.walks)
    write_dataset_table(table, output)
