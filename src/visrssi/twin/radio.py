"""The BLE radio model: which advertisements each gateway hears, at what RSSI, and when it uploads.

Received power, per advertisement and gateway (all in dB; docs/twin.md gives the sources):

    rssi = P1m_g + tx_b - 10 n_g log10(d) - sum(wall losses on the ray) + S_g(x, y) + drift_g(t)
           + heading gain of the beacon + channel offset_g,c + fast fading + interference noise

quantised to integers and cut off below the scanner's sensitivity; packets are also lost with a
probability that grows with distance and interference. S_g is a spatially correlated shadowing
field fixed per site (Gudmundson), so fingerprints are learnable. Each gateway batches what it
heard into one upload per second, stamped with its own clock, and sometimes misses an upload or
drops out for a while; with its duplicate filter on (the default) an upload carries at most one
reading per beacon, the latest heard. Everything is vectorised over advertisements.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from visrssi.twin.processes import ornstein_uhlenbeck
from visrssi.twin.settings import RadioSettings
from visrssi.twin.trajectory import Trajectory
from visrssi.twin.world import World

SHADOW_GRID_M = 0.5
WALL_GRID_M = 0.1
CHANNELS = 3  # BLE advertising channels 37, 38, 39


@dataclass(frozen=True)
class Emitter:
    """Anything the gateways hear: the site's beacons, then foreign devices (not in site.json)."""

    mac: str
    interval_s: float
    kind: str  # "iBeacon" or "Unknown"
    target: int  # index into world.targets, or -1 for fixed emitters
    position: np.ndarray | None  # fixed emitters: [x, y, z]
    minor: int


@dataclass(frozen=True)
class SiteRadio:
    """Radio properties fixed per site: they depend on the seed and the world only."""

    p1m: np.ndarray  # [gateways] RSSI at 1 m, dBm
    exponent: np.ndarray  # [gateways] path-loss exponent
    channel_offset: np.ndarray  # [gateways, 3] dB
    shadow: np.ndarray  # [gateways, nx, ny] dB, on the SHADOW_GRID_M grid
    wall_loss: np.ndarray  # [gateways, nx, ny] dB of walls between gateway and floor cell (WALL_GRID_M)
    tx_offset: np.ndarray  # [emitters] dB
    emitters: list[Emitter]
    battery: np.ndarray  # [emitters] percent
    reading_ms: np.ndarray  # [gateways] bool: this gateway's readings carry milliseconds


def shadowing_field(rng: np.random.Generator, width: float, depth: float, sigma_db: float,
                    decorrelation_m: float, count: int) -> np.ndarray:
    """`count` Gaussian fields with exponential (Gudmundson) correlation exp(-d / d_c): [count, nx, ny].

    Circulant embedding: on a grid padded to twice the site, the covariance is circulant, so an FFT
    diagonalises it; the real and imaginary parts of one complex draw are two independent fields.
    """
    nx = int(round(width / SHADOW_GRID_M)) + 1
    ny = int(round(depth / SHADOW_GRID_M)) + 1
    n1, n2 = 2 * nx, 2 * ny
    ix = np.minimum(np.arange(n1), n1 - np.arange(n1)) * SHADOW_GRID_M
    iy = np.minimum(np.arange(n2), n2 - np.arange(n2)) * SHADOW_GRID_M
    base = np.exp(-np.hypot(ix[:, None], iy[None, :]) / decorrelation_m)
    scale = np.sqrt(np.maximum(np.fft.fft2(base).real, 0.0) / (n1 * n2))
    fields = []
    for _ in range((count + 1) // 2):
        white = rng.standard_normal((n1, n2)) + 1j * rng.standard_normal((n1, n2))
        draw = np.fft.fft2(scale * white)[:nx, :ny]
        fields += [draw.real, draw.imag]
    return sigma_db * np.array(fields[:count])


def wall_loss_maps(world: World, radio: RadioSettings) -> np.ndarray:
    """COST-231 multi-wall loss from each gateway to every floor cell: [gateways, nx, ny] dB."""
    per_class = np.array([0.0, radio.wall_loss_db.light, radio.wall_loss_db.heavy])
    per_box = per_class[world.wall_class_index()]
    walls = np.nonzero(per_box > 0)[0]
    nx, ny = int(round(world.width / WALL_GRID_M)), int(round(world.depth / WALL_GRID_M))
    gx, gy = np.meshgrid((np.arange(nx) + 0.5) * WALL_GRID_M, (np.arange(ny) + 0.5) * WALL_GRID_M,
                         indexing="ij")
    cells = np.column_stack([gx.ravel(), gy.ravel()])
    maps = [world.wall_crossings(cells, np.broadcast_to(g.position[:2], cells.shape), walls) @ per_box[walls]
            for g in world.gateways]
    return np.array(maps).reshape(len(world.gateways), nx, ny)


def _grid_lookup(grid: np.ndarray, points: np.ndarray, cell_m: float) -> np.ndarray:
    ij = np.floor(np.asarray(points) / cell_m).astype(int)
    i = np.clip(ij[:, 0], 0, grid.shape[0] - 1)
    j = np.clip(ij[:, 1], 0, grid.shape[1] - 1)
    return grid[i, j]


def moved_shadowing(shadow: np.ndarray, world: World, surveyed: np.ndarray, radio: RadioSettings,
                    seed: int) -> np.ndarray:
    """The shadowing fields with each moved gateway's field decorrelated by its move.

    Shadowing belongs to the link. An indoor gateway stands inside the clutter, as both ends of a
    peer-to-peer link do, and there a displacement at either end decorrelates the shadowing
    independently and equally (Wang, Tameh and Nix, IEEE TVT 57(1), 2008). So a gateway moved by D
    keeps exp(-D / d_c) of its field, Gudmundson's correlation at the beacon's end, and draws the
    rest afresh from a seed of its new position: the field keeps its spread, and the same move gives
    the same field in every session. Two different moves of one gateway are taken as independent.
    """
    shadow = shadow.copy()
    for g, gateway in enumerate(world.gateways):
        moved_m = float(np.linalg.norm(np.asarray(gateway.position, float) - surveyed[g]))
        if moved_m == 0.0:
            continue
        where = np.round(np.asarray(gateway.position, float) * 1000).astype(np.int64)  # mm, in the room
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5AD10, g, *where.tolist()]))
        fresh = shadowing_field(rng, world.width, world.depth, radio.shadowing_sigma_db,
                                radio.shadowing_decorrelation_m, 1)[0]
        kept = np.exp(-moved_m / radio.shadowing_decorrelation_m)
        shadow[g] = kept * shadow[g] + np.sqrt(1.0 - kept ** 2) * fresh
    return shadow


def site_radio(world: World, radio: RadioSettings, seed: int, surveyed: np.ndarray | None = None) -> SiteRadio:
    """The site's radio for `world`; `surveyed`, the gateways' positions as surveyed [gateways, 3],
    decorrelates the shadowing of those that a session's changes moved."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5AD10]))
    n_gw = len(world.gateways)
    emitters = [
        Emitter(b.mac, b.advertising_interval_ms / 1000.0, "iBeacon" if b.ibeacon else "Unknown",
                world.targets.index(b) if b.role == "target" else -1, b.position, b.minor)
        for b in world.beacons
    ]
    for i in range(world.foreign_devices):
        position = np.array([rng.uniform(0.5, world.width - 0.5), rng.uniform(0.5, world.depth - 0.5), 1.0])
        mac = "".join(f"{v:02X}" for v in rng.integers(0, 256, 6))
        emitters.append(Emitter(mac, float(rng.uniform(0.3, 1.2)), "Unknown", -1, position, 0))
    lo, hi = radio.path_loss_exponent
    # the draws keep this order: a seed's site must not change
    p1m = radio.rssi_1m_dbm + rng.normal(0.0, radio.rssi_1m_spread_db, n_gw)
    exponent = rng.uniform(lo, hi, n_gw)
    channel_offset = rng.normal(0.0, radio.channel_offset_sigma_db, (n_gw, CHANNELS))
    shadow = shadowing_field(rng, world.width, world.depth, radio.shadowing_sigma_db,
                             radio.shadowing_decorrelation_m, n_gw)
    return SiteRadio(
        wall_loss=wall_loss_maps(world, radio),
        p1m=p1m,
        exponent=exponent,
        channel_offset=channel_offset,
        shadow=shadow if surveyed is None else moved_shadowing(shadow, world, surveyed, radio, seed),
        tx_offset=rng.normal(0.0, radio.tx_power_spread_db, len(emitters)),
        emitters=emitters,
        battery=rng.integers(80, 101, len(emitters)),
        reading_ms=np.arange(n_gw) % 2 == 0,
    )


@dataclass(frozen=True)
class Receptions:
    """Advertisements heard and uploaded: one row per reading, times in seconds from session start."""

    gateway: np.ndarray
    emitter: np.ndarray
    t_true: np.ndarray
    t_gateway: np.ndarray  # the gateway's clock
    rssi: np.ndarray  # int
    upload: np.ndarray  # index into Uploads
    # Noise-free truth, for measurement only (never written into the payloads): the mean received
    # power before shadowing, drift, channel offset, fading, interference and quantisation, and
    # the same plus the site's shadowing (the local mean a fingerprint can hold).
    mean_dbm: np.ndarray
    shadowed_dbm: np.ndarray


@dataclass(frozen=True)
class Uploads:
    """One POST per row, in arrival order at the collector."""

    gateway: np.ndarray
    t_gateway: np.ndarray  # the gateway's clock when it sent
    received_at: np.ndarray  # the collector's clock (= true time) when it arrived
    free: np.ndarray
    load: np.ndarray


def _advert_times(rng, interval_s, adv_delay_s, t0, t1):
    """Advertising events: each interval plus the BLE advDelay, a random 0-10 ms per event."""
    n = int(math.ceil((t1 - t0) / interval_s)) + 2
    steps = interval_s + rng.uniform(0.0, adv_delay_s, n)
    times = t0 + rng.uniform(0.0, interval_s) + np.cumsum(steps)
    return times[times < t1]


def _emitter_positions(world, trajectory, emitter, times):
    """Emitter positions [N, 3] and, for robot beacons, the heading of their antenna lobe."""
    if emitter.target < 0:
        return np.broadcast_to(emitter.position, (len(times), 3)), None
    beacon = world.targets[emitter.target]
    x, y, yaw = trajectory.camera_at(times)
    fwd, left, up = beacon.offset
    c, s = np.cos(yaw), np.sin(yaw)
    pos = np.column_stack([x + fwd * c - left * s, y + fwd * s + left * c, np.full(len(times), up)])
    return pos, yaw + math.radians(beacon.facing_deg)


def _dropouts(rng, n_gw, t0, t1, rate_per_h, mean_s):
    """Per gateway, a list of (start, end) outages from a Poisson process."""
    spans = []
    for _ in range(n_gw):
        count = rng.poisson(rate_per_h * (t1 - t0) / 3600.0)
        starts = rng.uniform(t0, t1, count)
        spans.append(np.column_stack([starts, starts + rng.exponential(mean_s, count)]))
    return spans


def _in_spans(times, spans):
    if len(spans) == 0:
        return np.zeros(len(times), bool)
    return np.any((times[:, None] >= spans[None, :, 0]) & (times[:, None] < spans[None, :, 1]), axis=1)


def simulate(world: World, site: SiteRadio, radio: RadioSettings, trajectory: Trajectory,
             duration_s: float, rng: np.random.Generator) -> tuple[Receptions, Uploads]:
    """Every reading the gateways upload during [0, duration_s), and every upload that arrives."""
    n_gw = len(world.gateways)
    gw_pos = np.array([g.position for g in world.gateways])
    interval = radio.upload_interval_s
    t0 = -interval  # the first upload also carries what was heard just before the start
    clock_offset = rng.normal(0.0, radio.clock_offset_sigma_s, n_gw)
    clock_rate = 1.0 + rng.normal(0.0, radio.clock_drift_ppm * 1e-6, n_gw)
    drift_t = np.arange(t0, duration_s + 2.0, 1.0)
    drift = ornstein_uhlenbeck(rng, drift_t, radio.drift_sigma_db, radio.drift_tau_s, n_gw)
    outages = _dropouts(rng, n_gw, t0, duration_s, radio.dropout_rate_per_h, radio.dropout_mean_s)
    for g, gateway in enumerate(world.gateways):
        if not gateway.powered:  # switched off: one outage as long as the session
            outages[g] = np.array([[t0, duration_s + interval]])
    k = 10.0 ** (radio.rician_k_db / 10.0)

    parts = []
    for e, emitter in enumerate(site.emitters):
        times = _advert_times(rng, emitter.interval_s, radio.adv_delay_max_ms / 1000.0, t0, duration_s)
        pos, lobe = _emitter_positions(world, trajectory, emitter, times)
        n = len(times)
        for g in range(n_gw):
            delta = gw_pos[g] - pos
            d = np.maximum(np.linalg.norm(delta, axis=1), 0.1)
            mean = (site.p1m[g] + site.tx_offset[e] - 10.0 * site.exponent[g] * np.log10(d)
                    - _grid_lookup(site.wall_loss[g], pos[:, :2], WALL_GRID_M))
            shadow = _shadow_at(site.shadow[g], pos[:, :2])
            rssi = mean + shadow + np.interp(times, drift_t, drift[:, g])
            if lobe is not None:
                # Antenna pattern plus the robot's body: a cardioid, 0 dB ahead, -depth dB behind.
                off_axis = np.arctan2(delta[:, 1], delta[:, 0]) - lobe
                heading = radio.heading_loss_db * 0.5 * (1.0 - np.cos(off_axis))
                rssi -= heading
                mean = mean - heading
            channel = rng.integers(0, CHANNELS, n)
            rssi += site.channel_offset[g, channel]
            # Rician fast fading, independent per advertisement on the channel the scanner heard.
            h = math.sqrt(k / (k + 1)) + math.sqrt(0.5 / (k + 1)) * (rng.standard_normal(n)
                                                                      + 1j * rng.standard_normal(n))
            rssi += 20.0 * np.log10(np.abs(h))
            zone = np.maximum(world.interference_weight(pos), world.interference_weight(gw_pos[g])[()])
            rssi += zone * rng.normal(0.0, radio.interference_noise_db, n)
            p_loss = (radio.loss_base + (1 - radio.loss_base)
                      / (1.0 + np.exp(-(d - radio.loss_d50_m) / radio.loss_width_m)))
            p_loss = np.clip(p_loss + zone * radio.interference_loss, 0.0, 1.0)
            heard = ((rssi >= radio.sensitivity_dbm) & (rng.random(n) >= p_loss)
                     & ~_in_spans(times, outages[g]))
            parts.append((np.full(heard.sum(), g), np.full(heard.sum(), e), times[heard],
                          np.round(rssi[heard]).astype(np.int64), mean[heard], mean[heard] + shadow[heard]))
    gateway, emitter_idx, t_true, rssi, mean_dbm, shadowed_dbm = (np.concatenate(c) for c in zip(*parts))

    # Uploads: every `interval` on the gateway's own phase, with jitter; late by network latency.
    up_g, up_t = [], []
    for g in range(n_gw):
        ticks = np.arange(rng.uniform(0.0, interval), duration_s + interval, interval)
        ticks = np.sort(ticks + rng.normal(0.0, radio.upload_jitter_s, len(ticks)))
        up_g.append(np.full(len(ticks), g)), up_t.append(ticks)
    up_gateway, up_true = np.concatenate(up_g), np.concatenate(up_t)
    order = np.lexsort((up_true, up_gateway))
    up_gateway, up_true = up_gateway[order], up_true[order]
    # Each reading goes in its gateway's first upload at or after it was heard.
    starts = np.searchsorted(up_gateway, np.arange(n_gw))
    ends = np.searchsorted(up_gateway, np.arange(n_gw), side="right")
    upload = np.empty(len(t_true), np.int64)
    for g in range(n_gw):
        mine = gateway == g
        upload[mine] = starts[g] + np.searchsorted(up_true[starts[g]:ends[g]], t_true[mine])
    valid = upload < ends[gateway]
    if radio.duplicate_filter:
        valid &= _latest_per_upload(gateway, upload, emitter_idx, t_true, valid)
    latency = radio.latency_median_s * np.exp(rng.normal(0.0, 0.5, len(up_true)))
    received = np.round(up_true + latency, 3)  # the collector stamps arrivals in milliseconds
    delivered = ((rng.random(len(up_true)) >= radio.missed_upload_prob)
                 & (received >= 0.0) & (received < duration_s))
    for g in range(n_gw):
        span = slice(starts[g], ends[g])
        delivered[span] &= ~_in_spans(up_true[span], outages[g])
    keep = valid & delivered[np.minimum(upload, len(up_true) - 1)]

    arrival = np.nonzero(delivered)[0][np.argsort(received[delivered], kind="stable")]
    new_index = np.full(len(up_true), -1)
    new_index[arrival] = np.arange(len(arrival))
    to_gateway_clock = lambda g, t: clock_offset[g] + clock_rate[g] * t  # noqa: E731
    n_up = len(arrival)
    uploads = Uploads(
        gateway=up_gateway[arrival],
        t_gateway=to_gateway_clock(up_gateway[arrival], up_true[arrival]),
        received_at=received[arrival],
        free=np.clip(97 + np.round(np.cumsum(rng.normal(0, 0.3, n_up))), 60, 100).astype(int),
        load=np.round(rng.uniform(0.02, 0.3, n_up), 2),
    )
    sel = np.nonzero(keep)[0]
    sel = sel[np.lexsort((t_true[sel], new_index[upload[sel]]))]
    receptions = Receptions(
        gateway=gateway[sel], emitter=emitter_idx[sel], t_true=t_true[sel],
        t_gateway=to_gateway_clock(gateway[sel], t_true[sel]), rssi=rssi[sel],
        upload=new_index[upload[sel]], mean_dbm=mean_dbm[sel], shadowed_dbm=shadowed_dbm[sel],
    )
    return receptions, uploads


def _latest_per_upload(gateway, upload, emitter, t_true, valid):
    """The gateway's duplicate filter: of each beacon's readings in one upload, only the latest.

    Minew G1 firmware with duplicate filtering on reports every MAC at most once per upload
    interval, so the body carries one advertisement's RSSI, not an average of several (which one
    the firmware keeps is not documented; the latest is assumed).
    """
    rows = np.nonzero(valid)[0]
    rows = rows[np.lexsort((t_true[rows], emitter[rows], upload[rows], gateway[rows]))]
    group = np.column_stack([gateway[rows], upload[rows], emitter[rows]])
    last = np.r_[np.any(group[1:] != group[:-1], axis=1), True] if len(rows) else np.zeros(0, bool)
    latest = np.zeros(len(valid), bool)
    latest[rows[last]] = True
    return latest


def _shadow_at(field: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Bilinear lookup of a shadowing field at floor points [N, 2]."""
    coords = (np.asarray(points) / SHADOW_GRID_M).T
    return ndimage.map_coordinates(field, coords, order=1, mode="nearest")
