"""Realism of the twin's radio model: each check is statistical and would fail on a broken model."""

import numpy as np
import pytest
from scipy import stats

from visrssi.core import config
from visrssi.twin import writer
from visrssi.twin.settings import TwinSessionSettings

# Switch off everything but the part under test, so a check measures that part alone. The
# gateways' duplicate filter is off too: these checks look at every advertisement heard.
QUIET = {"shadowing_sigma_db": 0.0, "heading_loss_db": 0.0, "rician_k_db": 20.0, "drift_sigma_db": 0.0,
         "channel_offset_sigma_db": 0.0, "interference_noise_db": 0.0, "duplicate_filter": False}


def run(radio=None, duration=300.0, session="s01", seed=7):
    cfg = config.load(overrides={"twin": {"seed": seed, "duration_s": duration, "render": False,
                                          "radio": radio or {}}})
    twin = writer.Twin(TwinSessionSettings.from_config(cfg))
    plan = writer.plan_session(twin, session)
    rec = plan.receptions
    return twin, plan, rec


def target_geometry(twin, plan, rec):
    """For target-beacon readings: gateway, 3-D distance, walls crossed (light, heavy), floor point."""
    world = twin.world
    target = np.array([e.target for e in twin.radio.emitters])[rec.emitter]
    keep = target >= 0
    x, y, _ = plan.trajectory.camera_at(rec.t_true[keep])
    gw = np.array([g.position for g in world.gateways])[rec.gateway[keep]]
    floor = np.column_stack([x, y])
    d = np.sqrt(((floor - gw[:, :2]) ** 2).sum(axis=1) + (0.9 - gw[:, 2]) ** 2)
    crossed = world.wall_crossings(floor, gw[:, :2])
    cls = world.wall_class_index()
    walls = np.column_stack([crossed[:, cls == 1].sum(axis=1), crossed[:, cls == 2].sum(axis=1)])
    return rec.gateway[keep], d, walls, floor, rec.rssi[keep].astype(float)


def fit_path_loss(d, walls, rssi, sensitivity=-100.0):
    """Least squares rssi = a - 10 n log10 d - L_light - L_heavy, refitted on readings whose
    prediction sits well above the sensitivity, so the cut-off does not flatten the slope."""
    design = np.column_stack([np.ones(len(d)), -10 * np.log10(d), -walls])
    coef, *_ = np.linalg.lstsq(design, rssi, rcond=None)
    for _ in range(3):
        ok = design @ coef >= sensitivity + 12
        coef, *_ = np.linalg.lstsq(design[ok], rssi[ok], rcond=None)
    return coef, rssi - design @ coef


@pytest.mark.parametrize("low, high", [(1.8, 2.0), (2.8, 3.0)])
def test_fitted_path_loss_exponent_lies_in_the_configured_range(low, high):
    twin, plan, rec = run({**QUIET, "path_loss_exponent": [low, high]})
    gateway, d, walls, _, rssi = target_geometry(twin, plan, rec)
    fitted = []
    for g in range(len(twin.world.gateways)):
        mine = gateway == g
        coef, _ = fit_path_loss(d[mine], walls[mine], rssi[mine])
        fitted.append(coef[1])
    assert low - 0.1 <= np.median(fitted) <= high + 0.1
    assert np.all((np.array(fitted) > low - 0.3) & (np.array(fitted) < high + 0.3))


def test_fast_fading_spread_at_a_fixed_position_matches_the_rician_k():
    k_db = 0.0
    twin, _, rec = run({**QUIET, "rician_k_db": k_db}, duration=600.0)
    # A static beacon 3.5 m from gw2, far above the sensitivity: only fading and rounding vary.
    beacon = next(i for i, e in enumerate(twin.radio.emitters) if e.mac == "AC233FA018E3")
    rssi = rec.rssi[(rec.emitter == beacon) & (rec.gateway == 1)].astype(float)
    assert len(rssi) > 500
    k = 10 ** (k_db / 10)
    amplitude = stats.rice(b=np.sqrt(2 * k), scale=np.sqrt(1 / (2 * (k + 1))))
    expected = np.sqrt(np.var(20 * np.log10(amplitude.rvs(200_000, random_state=1))) + 1 / 12)
    assert rssi.std() == pytest.approx(expected, rel=0.12)
    # And the spread really follows the configuration: a strong line of sight narrows it.
    _, _, steady = run({**QUIET, "rician_k_db": 15.0}, duration=600.0)
    steady_rssi = steady.rssi[(steady.emitter == beacon) & (steady.gateway == 1)].astype(float)
    assert steady_rssi.std() < 0.5 * rssi.std()


def test_shadowing_is_fixed_per_site_with_the_configured_spread():
    sigma = 5.0
    radio = {**QUIET, "shadowing_sigma_db": sigma}
    cells = []
    for session in ("s01", "s02"):
        twin, plan, rec = run(radio, duration=400.0, session=session)
        gateway, d, walls, floor, rssi = target_geometry(twin, plan, rec)
        means = {}
        for g in range(len(twin.world.gateways)):
            mine = gateway == g
            _, residual = fit_path_loss(d[mine], walls[mine], rssi[mine])
            keys = np.floor(floor[mine] / 0.5).astype(int)
            for key in {tuple(k) for k in keys}:
                sel = np.all(keys == key, axis=1)
                if sel.sum() >= 10:
                    means[(g, *key)] = residual[sel].mean()
        cells.append(means)
    both = sorted(set(cells[0]) & set(cells[1]))
    assert len(both) > 40
    a = np.array([cells[0][c] for c in both])
    b = np.array([cells[1][c] for c in both])
    # The same spot looks the same in two sessions: the shadowing belongs to the site.
    assert np.corrcoef(a, b)[0, 1] > 0.7
    assert 0.6 * sigma <= np.std(np.concatenate([a, b])) <= 1.3 * sigma


def test_packet_delivery_falls_with_distance():
    # Every advertisement heard, not the one per upload that the duplicate filter reports.
    twin, plan, rec = run({"duplicate_filter": False}, duration=600.0)
    gateway, d, _, _, _ = target_geometry(twin, plan, rec)
    target = np.array([e.target for e in twin.radio.emitters])[rec.emitter]
    fast = target[target >= 0] == 0  # the 100 ms beacon: 10 adverts a second
    seconds = np.floor(rec.t_true[target >= 0][fast]).astype(int)
    per_second = {}
    for g, s, dist in zip(gateway[fast], seconds, d[fast]):
        count, total = per_second.get((g, s), (0, 0.0))
        per_second[(g, s)] = (count + 1, total + dist)
    counts = np.array([c for c, _ in per_second.values()])
    dists = np.array([t / c for c, t in per_second.values()])
    near, far = counts[dists < 4].mean(), counts[dists > 9].mean()
    assert near > 1.3 * far
    assert stats.spearmanr(dists, counts).statistic < -0.2


def test_duplicate_filter_reports_each_beacon_once_per_upload_with_its_latest_advert():
    _, _, everything = run({"duplicate_filter": False}, duration=120.0)
    _, _, filtered = run({"duplicate_filter": True}, duration=120.0)
    pairs = filtered.upload * 1000 + filtered.emitter
    assert len(np.unique(pairs)) == len(pairs)  # at most one reading per beacon and upload
    # The filter consumes no randomness, so it only drops readings: each kept one is the latest
    # reading of its beacon in the same upload of the unfiltered run.
    latest = {}
    for u, e, t, r in zip(everything.upload, everything.emitter, everything.t_true, everything.rssi):
        if t >= latest.get((u, e), (-np.inf,))[0]:
            latest[(u, e)] = (t, r)
    assert {(u, e): (t, r) for u, e, t, r in zip(filtered.upload, filtered.emitter, filtered.t_true,
                                                  filtered.rssi)} == latest
    # The 100 ms target beacon is heard several times per upload without the filter.
    assert len(everything.rssi) > 1.5 * len(filtered.rssi)
