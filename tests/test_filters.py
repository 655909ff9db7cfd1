"""The RSSI filters (visrssi.dataset.filters): hand-computed cases, gaps, causality, the stage."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest

from visrssi.core import config as visrssi_config
from visrssi.dataset import filters
from visrssi.parse import parse_session
from visrssi.parse.settings import ParseSettings
from visrssi.provenance import dag
from visrssi.report.filters import approaching, lag_s, with_truth
from visrssi.testing.project import REPO_ROOT, built_copy, defaults, run
from visrssi.twin.settings import TwinSessionSettings
from visrssi.twin.writer import Twin, write_session


CAUSAL = [("kalman", True), ("moving_average", True), ("fourier", True), ("particle", True), ("grey", True)]
OFFLINE = [("kalman", False), ("moving_average", False), ("fourier", False)]
VISRSSI = shutil.which("visrssi") or "visrssi"


def settings(method: str, causal: bool = True, max_gap_s: float = 10.0, **params) -> filters.FilterSettings:
    """config.yaml's settings for `method`, with `params` overriding keys of its block."""
    block = {} if method == "none" else {method: params}
    return filters.FilterSettings.from_config(visrssi_config.load(overrides={
        "filter": {"method": method, "causal": causal, **block}, "interpolate": {"max_gap_s": max_gap_s}}))


def series(t_s, rssi, gateway="G1", beacon="B1") -> pd.DataFrame:
    n = len(t_s)
    return pd.DataFrame({"session": "s01", "seq": np.arange(1, n + 1), "gateway": gateway, "beacon": beacon,
                         "t": np.round(np.asarray(t_s, float) * 1e9).astype(np.int64),
                         "rssi": np.asarray(rssi).astype(np.int16), "image": None,
                         "received_at": np.round(np.asarray(t_s, float) * 1e9).astype(np.int64)})


def filtered(method, t_s, rssi, causal=True, max_gap_s=10.0, **params) -> np.ndarray:
    return filters.apply_filter(series(t_s, rssi), settings(method, causal, max_gap_s, **params))[
        "rssi"].to_numpy(np.float64)


# --- hand-computed cases: a step, a constant with noise, a gap -------------------------------------

def test_kalman_step_and_constant_by_hand():
    # R = 1, q = 1 dB^2/s, 1 s apart: P0 = 1, predicted 2, gain 2/3, so 0 -> 10 gives 6.667.
    step = filtered("kalman", [0, 1], [0, 10], process_var_db2_per_s=1.0, measurement_var_db2=1.0)
    assert step == pytest.approx([0.0, 20 / 3], abs=1e-6)
    # Without process noise the causal filter is the running mean, the smoother the overall mean.
    noisy = [-71, -69, -70, -74]
    running = filtered("kalman", [0, 1, 2, 3], noisy, process_var_db2_per_s=1e-12, measurement_var_db2=4.0)
    assert running == pytest.approx([-71, -70, -70, -71], abs=1e-4)
    smooth = filtered("kalman", [0, 1, 2, 3], noisy, causal=False, process_var_db2_per_s=1e-12,
                      measurement_var_db2=4.0)
    assert smooth == pytest.approx([-71] * 4, abs=1e-4)


def test_kalman_uses_the_time_between_readings():
    # A reading 4 s after the last: predicted P = 1 + 4, gain 5/6.
    out = filtered("kalman", [0, 4], [0, 12], process_var_db2_per_s=1.0, measurement_var_db2=1.0)
    assert out[1] == pytest.approx(10.0, abs=1e-6)


def test_moving_average_step_by_hand():
    t, step = [0, 1, 2, 3, 4, 5], [0, 0, 0, 9, 9, 9]
    assert filtered("moving_average", t, step, window_s=3.0) == pytest.approx([0, 0, 0, 3, 6, 9])
    # centred: [t - 1.5, t + 1.5]
    assert filtered("moving_average", t, step, causal=False, window_s=3.0) == pytest.approx(
        [0, 0, 3, 6, 9, 9])
    # irregular times: the window is in seconds, not readings (t = 3.5 sees 2.5 and 3.5 only)
    assert filtered("moving_average", [0, 2.5, 3.5], [0, 6, 9], window_s=3.0)[2] == pytest.approx(7.5)


def test_fourier_first_order_step_by_hand():
    # Butterworth order 1, cut-off a quarter of the grid rate: y[n] = (x[n] + x[n-1]) / 2.
    params = dict(order=1, cutoff_hz=0.25, grid_hz=1.0)
    assert filtered("fourier", [0, 1, 2, 3], [0, 0, 10, 10], **params) == pytest.approx([0, 0, 5, 10])
    # 2 s between readings is two grid steps: the old value is held for one, so the step arrives whole.
    assert filtered("fourier", [0, 1, 3], [0, 0, 10], **params) == pytest.approx([0, 0, 5])
    assert filtered("fourier", [0, 2, 3], [0, 10, 10], **params) == pytest.approx([0, 5, 10])


def test_fourier_offline_is_zero_phase_and_keeps_a_constant():
    t = np.arange(20.0)
    step = np.r_[np.zeros(10), np.full(10, 10)]
    out = filtered("fourier", t, step, causal=False)
    assert out + out[::-1] == pytest.approx(np.full(20, 10.0), abs=1e-3)  # symmetric about the step
    for causal in (True, False):
        assert filtered("fourier", t, np.full(20, -65), causal=causal) == pytest.approx(np.full(20, -65.0))


def test_particle_filter_matches_the_kalman_step():
    # As the Kalman case: prior sd 1, 1 s of spread 1 dB/sqrt(s), so a step to 3 is followed 2/3 of the way.
    out = filtered("particle", [0, 1], [0, 3], particles=20000, process_sd_db_per_sqrt_s=1.0,
                   measurement_sd_db=1.0)
    assert out[0] == 0 and out[1] == pytest.approx(2.0, abs=0.05)


def test_particle_filter_damps_a_noisy_constant():
    rng = np.random.default_rng(1)
    noisy = np.round(-70 + rng.normal(0, 5, 200))
    out = filtered("particle", np.arange(200.0), noisy)
    assert np.std(out[20:] + 70) < 0.6 * np.std(noisy[20:] + 70)


def test_grey_model_overshoots_a_step_by_hand():
    # x0 = 120, 120, 130 (offset 120), dt = 1: x1 = 120, 240, 370; background 180, 305;
    # a = -10 / 125, b = 120 + 180 a; output -a (120 - b / a) e^(-2a) - 120 = 15.18.
    out = filtered("grey", [0, 1, 2], [0, 0, 10], readings=3)
    expected = 0.08 * (120 + 105.6 / 0.08) * np.exp(0.16) - 120
    assert out == pytest.approx([0, 0, expected], abs=1e-6) and out[2] > 15
    assert filtered("grey", [0, 1, 2, 3], [-70] * 4) == pytest.approx([-70] * 4)


@pytest.mark.parametrize("method,causal", CAUSAL + OFFLINE)
def test_no_state_crosses_a_gap(method, causal):
    rng = np.random.default_rng(2)
    before, after = np.arange(0.0, 20.0), np.arange(35.0, 60.0)  # 15 s apart: above max_gap_s 10
    z = np.round(-70 + rng.normal(0, 5, 45))
    z[:20] -= 20  # a different level before the gap
    whole = filtered(method, np.r_[before, after], z, causal=causal, max_gap_s=10.0)
    alone = filtered(method, after, z[20:], causal=causal, max_gap_s=10.0)
    if method == "particle":  # its draws continue across the gap, but nothing of the old level does
        assert whole[20] == z[20] and abs(whole[20:].mean() - alone.mean()) < 1.0
    else:
        assert whole[20:] == pytest.approx(alone, abs=1e-9)
    if causal:
        assert whole[20] == z[20]  # a segment starts at its first reading
    if method in ("kalman", "fourier", "particle"):  # a state without a finite memory
        # With a larger max_gap_s the series is one segment, and the old level does reach past the gap.
        joined = filtered(method, np.r_[before, after], z, causal=causal, max_gap_s=20.0)
        assert abs(joined[20] - alone[0]) > 1.0


def test_grey_window_restarts_after_a_gap():
    z = [-90, -90, -90, -60, -60, -60]
    out = filtered("grey", [0, 1, 2, 20, 21, 22], z, readings=4, max_gap_s=10.0)
    assert out[3:5] == pytest.approx([-60, -60])  # the first two of a segment pass unchanged
    assert out[5] == pytest.approx(-60)


@pytest.mark.parametrize("method,causal", CAUSAL)
def test_causal_variants_never_read_the_future(method, causal):
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.5, 2.0, 60))
    z = np.round(-70 + rng.normal(0, 5, 60))
    changed = z.copy()
    changed[40:] = np.round(-40 + rng.normal(0, 5, 20))
    a = filtered(method, t, z, causal=causal)
    b = filtered(method, t, changed, causal=causal)
    assert np.array_equal(a[:40], b[:40])
    assert not np.array_equal(a[40:], b[40:])


@pytest.mark.parametrize("method,causal", OFFLINE)
def test_offline_variants_do_read_the_future(method, causal):
    t = np.arange(60.0)
    z = np.full(60, -70)
    changed = z.copy()
    changed[40:] = -40
    assert not np.array_equal(filtered(method, t, z, causal=False)[:40],
                              filtered(method, t, changed, causal=False)[:40])


def test_series_are_filtered_apart_and_rows_keep_their_order():
    a = series([0, 1, 2, 3], [-60, -60, -60, -60], gateway="G1")
    b = series([0.5, 1.5, 2.5, 3.5], [-90, -90, -90, -90], gateway="G2")
    both = pd.concat([a, b]).sort_values("t", kind="stable").reset_index(drop=True)
    out = filters.apply_filter(both, settings("moving_average", window_s=10.0))
    assert out.drop(columns="rssi").equals(both.drop(columns="rssi"))
    assert out["rssi"].dtype == np.float32
    assert out.loc[out["gateway"] == "G1", "rssi"].tolist() == [-60] * 4
    assert out.loc[out["gateway"] == "G2", "rssi"].tolist() == [-90] * 4


def test_none_returns_the_readings_unchanged():
    readings = series([0, 1, 2], [-60, -70, -80])
    assert filters.apply_filter(readings, settings("none")) is readings


def test_particle_draws_are_reproducible_per_series():
    z = np.round(-70 + np.random.default_rng(4).normal(0, 5, 30))
    first = filtered("particle", np.arange(30.0), z)
    assert np.array_equal(first, filtered("particle", np.arange(30.0), z))


def test_bad_settings_are_refused_naming_the_key():
    with pytest.raises(filters.FilterError, match="filter.fourier.cutoff_hz"):
        filtered("fourier", [0, 1, 2], [0, 0, 0], cutoff_hz=3.0, grid_hz=4.0)
    with pytest.raises(visrssi_config.ConfigError, match="filter.method"):
        visrssi_config.validate({"filter": {"method": "median"}})


# --- the stage in the workflow ----------------------------------------------------------------------

def test_the_filter_stage_declares_only_the_chosen_method():
    jobs = dag.snakemake_jobs(REPO_ROOT, config={"filter": {"method": "kalman"}})
    job = next(j for j in jobs if j.rule == "filter")
    assert job.params == ["filter.causal", "filter.kalman", "filter.method", "interpolate.max_gap_s"]
    assert job.outputs == [f"results/filtered/{job.wildcards['session']}.parquet"]
    window = next(j for j in jobs if j.rule == "window")
    assert f"results/filtered/{window.wildcards['session']}.parquet" in window.inputs


UPSTREAM = {"twin_site", "twin_session", "parse", "keyframes", "features", "match", "map", "align",
            "poses", "audit", "report_filters"}


def planned_rules(root) -> set[str]:
    """The rules a `snakemake all` would run now, from its dry run's job table."""
    text = run(["snakemake", "--cores", "1", "--dry-run", "--quiet", "rules", "all"], root).stdout
    if "Job stats:" not in text:
        return set()  # nothing to be done
    table = text.split("Job stats:", 1)[1].split("total", 1)[0]
    return {line.split()[0] for line in table.splitlines()[3:] if line.strip()}


@pytest.mark.e2e
def test_lineage_shows_the_filter_and_a_change_reruns_only_what_follows(tiny_run, tmp_path):
    root = built_copy(tiny_run, tmp_path / "copy")
    artifact = "results/windows/s01.parquet"
    report = json.loads(run([VISRSSI, "lineage", artifact, "--json"], root).stdout)
    stage = next(s for s in report["stages"] if s["name"] == "filter@s01")
    assert any(c["path"] == "src/visrssi/dataset/filters.py" for c in stage["code"])
    assert planned_rules(root) == set()

    # Switching the method reruns the filter and what follows it, nothing upstream (the Kalman
    # block is written with its defaults, so that lineage can show it; DVC tracks written keys).
    config = root / "config.yaml"
    config.write_text(config.read_text() + "filter:\n  method: kalman\n"
                      "  kalman: {process_var_db2_per_s: 4.0, measurement_var_db2: 25.0}\n")
    planned = planned_rules(root)
    assert {"filter", "window", "interpolate", "split", "normalize", "train"} <= planned
    assert not planned & UPSTREAM
    run(["snakemake", "--cores", "2", artifact], root)
    report = json.loads(run([VISRSSI, "lineage", artifact, "--json"], root).stdout)
    stage = next(s for s in report["stages"] if s["name"] == "filter@s01")
    params = {p["key"]: p["value"] for p in stage["params"]}
    assert params["filter.method"] == "kalman"
    assert params["filter.kalman"] == {"process_var_db2_per_s": 4.0, "measurement_var_db2": 25.0}
    assert stage["outs"][0]["state"] == "ok"


# --- the twin's noise-free truth --------------------------------------------------------------------

def test_the_twin_truth_names_every_reading_and_only_measurement_reads_it(tmp_path):
    """Also: with method none the stage hands window the readings as parse wrote them."""
    config = visrssi_config.load(overrides={"twin": {"render": False, "duration_s": 20.0, "seed": 3}})
    raw = tmp_path / "raw"
    (raw / "sessions").mkdir(parents=True)
    twin = TwinSessionSettings.from_config(config)
    (raw / "site.json").write_text(json.dumps(Twin(twin).site_json()))
    write_session(twin, "s01", raw)
    readings = parse_session(raw / "sessions/s01/payloads.jsonl", raw / "sessions/s01/session.json",
                             raw / "site.json", defaults(ParseSettings)).readings
    # With method none the window step reads exactly the table parse wrote.
    readings.to_parquet(tmp_path / "readings.parquet", index=False)
    filters.main(readings=tmp_path / "readings.parquet", output=tmp_path / "filtered.parquet",
                 settings=settings("none"))
    passed = pd.read_parquet(tmp_path / "filtered.parquet")
    assert passed.equals(pd.read_parquet(tmp_path / "readings.parquet"))
    assert passed.dtypes.equals(pd.read_parquet(tmp_path / "readings.parquet").dtypes)
    joined = with_truth(readings, pd.read_parquet(raw / "truth/rssi/s01.parquet"))
    assert len(joined) == len(readings) > 100
    # the noise the twin adds (shadowing aside) is a few dB, not a mismatch of tens
    assert 2.0 < np.sqrt(np.mean((joined["rssi"] - joined["shadowed_dbm"]) ** 2)) < 10.0
    assert "mean_dbm" not in (raw / "sessions/s01/payloads.jsonl").read_text()

    jobs = dag.snakemake_jobs(REPO_ROOT)
    readers = {j.rule for j in jobs if any("/truth/rssi/" in i for i in j.inputs)}
    assert readers == {"report_filters"}


def test_the_comparison_finds_a_known_lag_and_overshoot():
    t = np.arange(0.0, 120.0, 0.5)
    truth = -80 + 15 * np.sin(2 * np.pi * t / 40)
    table = pd.DataFrame({"gateway": "G1", "beacon": "B1", "t_true": np.round(t * 1e9).astype(np.int64),
                          "shadowed_dbm": truth, "mean_dbm": truth,
                          "late": -80 + 15 * np.sin(2 * np.pi * (t - 1.5) / 40)})
    assert lag_s(table, "late", max_gap_s=10.0) == pytest.approx(1.5)
    assert lag_s(table, "shadowed_dbm", max_gap_s=10.0) == 0.0
    rising = approaching(table)
    # 15 dB amplitude over 40 s rises faster than 2 dB/s only near the sine's upward zero crossings
    assert rising.any() and not rising.all()
    assert np.all(np.cos(2 * np.pi * t[rising] / 40) > 0)
