"""How the RSSI filters compare (docs/filters.md): every method on the same readings, measured
against the twin's noise-free signal where there is one, and the figure of one series with each
filter over it (after the original work's comparison, chapter 2.4 of the thesis).

Measures, over the target beacons' series (all per reading, on the truth's time base):
- `rmse_mean_db`: RMSE to `mean_dbm`, the mean received power before shadowing and noise;
- `rmse_shadowed_db`: RMSE to `shadowed_dbm`, that plus the site's shadowing (the local mean);
- `lag_s`: the shift of the best cross-correlation with `shadowed_dbm`, on a 0.1 s grid within
  each gap-free segment (positive: the filter trails the signal);
- `overshoot_on_approach_db`: the mean of (filtered - shadowed_dbm) while the noise-free signal
  rises faster than APPROACH_DB_PER_S, i.e. while the robot approaches the gateway (positive: above
  the signal, as an overshooting filter; negative: below it, as a lagging one).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from visrssi.dataset.filters import SERIES, apply_filter, segments  # noqa: E402
from visrssi.dataset.settings import CAUSAL_ONLY, FilterComparisonSettings, FilterSettings  # noqa: E402
from visrssi.contract.site import load_site  # noqa: E402
from visrssi.report.plots import PNG_METADATA  # noqa: E402
from visrssi.report.tables import markdown  # noqa: E402

APPROACH_DB_PER_S = 2.0
LAG_GRID_S = 0.1
MAX_LAG_S = 5.0
TRUTH = ["seq", "gateway", "beacon", "occurrence"]


def variant_name(settings: FilterSettings) -> str:
    if settings.method == "none" or settings.method in CAUSAL_ONLY:
        return settings.method
    return f"{settings.method} ({'causal' if settings.causal else 'offline'})"


def with_truth(readings: pd.DataFrame, truth: pd.DataFrame) -> pd.DataFrame:
    """The readings with the twin's `mean_dbm`, `shadowed_dbm` and true time `t_true` joined on.

    A reading is matched by its upload, gateway, beacon and its rank among that beacon's readings
    in the upload; a reading whose RSSI differs from the truth's would mean a wrong match.
    """
    keyed = readings.assign(occurrence=readings.groupby(["seq", "beacon"], sort=False).cumcount())
    joined = keyed.merge(truth.rename(columns={"t": "t_true", "rssi": "rssi_truth"}), on=TRUTH,
                         how="left", validate="one_to_one")
    if joined["rssi_truth"].isna().any() or (joined["rssi_truth"] != joined["rssi"]).any():
        raise ValueError("readings and truth/rssi do not match one to one; regenerate the twin session")
    return joined.drop(columns=["occurrence", "rssi_truth"])


def lag_s(table: pd.DataFrame, column: str, max_gap_s: float) -> float:
    """The shift of the best cross-correlation of `column` with `shadowed_dbm`, pooled over series."""
    steps = int(round(MAX_LAG_S / LAG_GRID_S))
    pairs = []
    for _, one in table.groupby(SERIES, sort=True):
        one = one.sort_values("t_true", kind="stable")
        t = (one["t_true"].to_numpy(np.int64) - one["t_true"].iloc[0]) / 1e9
        seg = segments(one["t_true"].to_numpy(np.int64), max_gap_s)
        for s in np.unique(seg):
            ts = t[seg == s]
            grid = np.arange(ts[0], ts[-1], LAG_GRID_S)
            if len(grid) <= 2 * steps:
                continue
            f = np.interp(grid, ts, one[column].to_numpy(np.float64)[seg == s])
            g = np.interp(grid, ts, one["shadowed_dbm"].to_numpy(np.float64)[seg == s])
            pairs.append((f - f.mean(), g - g.mean()))
    if not pairs:
        return float("nan")
    shifts = np.arange(-steps, steps + 1)
    # f(t) against g(t - k): positive k means f trails g.
    score = [sum(float(f[max(k, 0):len(f) + min(k, 0)] @ g[max(-k, 0):len(g) - max(k, 0)]) for f, g in pairs)
             for k in shifts]
    return float(shifts[int(np.argmax(score))] * LAG_GRID_S)


def approaching(table: pd.DataFrame) -> np.ndarray:
    """Readings where the noise-free mean rises faster than APPROACH_DB_PER_S since the last one."""
    ordered = table.sort_values([*SERIES, "t_true"], kind="stable")
    same = (ordered[SERIES].shift() == ordered[SERIES]).all(axis=1)
    rate = ordered["mean_dbm"].diff() / (ordered["t_true"].diff() / 1e9)
    rising = same & (rate > APPROACH_DB_PER_S)
    return rising.reindex(table.index).to_numpy(bool)


def compare(readings: pd.DataFrame, settings: FilterComparisonSettings,
            targets: list[str]) -> tuple[pd.DataFrame, dict[str, pd.DataFrame]]:
    """One row per filter variant on the target beacons' readings, and each variant's output.

    Without truth (recorded data) the truth columns are left empty.
    """
    mine = readings[readings["beacon"].isin(targets)].reset_index(drop=True)
    outputs, rows = {}, []
    has_truth = "shadowed_dbm" in mine.columns
    approach = approaching(mine) if has_truth else None
    max_gap_s = settings.max_gap_s
    for variant in settings.variants():
        name = variant_name(variant)
        out = apply_filter(mine, variant)
        outputs[name] = out
        row = {"filter": name, "method": variant.method, "causal": variant.causal or variant.method in CAUSAL_ONLY}
        if has_truth:
            y = out["rssi"].to_numpy(np.float64)
            row["rmse_mean_db"] = float(np.sqrt(np.mean((y - mine["mean_dbm"]) ** 2)))
            row["rmse_shadowed_db"] = float(np.sqrt(np.mean((y - mine["shadowed_dbm"]) ** 2)))
            row["lag_s"] = lag_s(mine.assign(filtered=y), "filtered", max_gap_s)
            row["overshoot_on_approach_db"] = float(np.mean((y - mine["shadowed_dbm"])[approach]))
        rows.append(row)
    return pd.DataFrame(rows).round(3), outputs


def example_series(readings: pd.DataFrame, targets: list[str], span_s: float = 120.0) -> pd.Series:
    """The rows of the figure's series: the most-heard target series, over the `span_s` seconds
    around its largest rise (an approach), so that lag and overshoot show."""
    mine = readings[readings["beacon"].isin(targets)]
    gateway, beacon = mine.groupby(SERIES).size().idxmax()
    one = mine[(mine["gateway"] == gateway) & (mine["beacon"] == beacon)].sort_values("t", kind="stable")
    t = one["t"].to_numpy(np.int64)
    level = one["rssi"].rolling(9, center=True, min_periods=1).median().to_numpy()
    centre = t[int(np.argmax(np.gradient(level)))]
    half = int(span_s / 2 * 1e9)
    start = max(t[0], min(centre - half, t[-1] - 2 * half))
    return pd.Series((t >= start) & (t <= start + 2 * half), index=one.index)


def filters_figure(readings: pd.DataFrame, outputs: dict[str, pd.DataFrame], targets: list[str],
                   gateway_names: Mapping[str, str], out: Path | str) -> None:
    """One raw series with each filter over it, one panel per filter (like the thesis' figure)."""
    rows = example_series(readings[readings["beacon"].isin(targets)].reset_index(drop=True), targets)
    chosen = rows.index[rows.to_numpy()]
    shown = {name: o for name, o in outputs.items() if name != "none"}
    figure, axes = plt.subplots(len(shown), 1, figsize=(8, 1.9 * len(shown)), sharex=True, sharey=True)
    base = outputs["none"].loc[chosen]
    t0 = base["t"].iloc[0]
    seconds = (base["t"] - t0) / 1e9
    for axis, (name, out_table) in zip(np.atleast_1d(axes), shown.items()):
        axis.plot(seconds, base["rssi"], ".", color="0.6", ms=3, label="raw")
        if "shadowed_dbm" in base.columns:
            axis.plot(seconds, base["shadowed_dbm"], "-", color="k", lw=1, label="noise-free (shadowed)")
        axis.plot(seconds, out_table.loc[chosen, "rssi"], "-", color="C3", lw=1.3, label=name)
        axis.legend(fontsize=7, loc="lower right", ncol=3)
        axis.grid(alpha=0.3)
        axis.set_ylabel("dBm")
    gateway, beacon = base["gateway"].iloc[0], base["beacon"].iloc[0]
    np.atleast_1d(axes)[0].set_title(f"{base['session'].iloc[0]}: beacon {beacon} at gateway "
                                     f"{gateway_names.get(gateway, gateway)}", fontsize=9)
    np.atleast_1d(axes)[-1].set_xlabel("time (s)")
    figure.tight_layout()
    figure.savefig(out, dpi=110, metadata=PNG_METADATA)
    plt.close(figure)


DB = "{:.2f}"
FILTER_COLUMNS = {"filter": ("Filter", ""), "rmse_mean_db": ("RMSE to mean (dB)", DB),
                  "rmse_shadowed_db": ("RMSE to shadowed mean (dB)", DB), "lag_s": ("Lag (s)", "{:.1f}"),
                  "overshoot_on_approach_db": ("Error on approach (dB)", DB)}


def main(readings: list[str], truth: list[str], site: str, settings: FilterComparisonSettings, csv: str, md: str,
         figure: str) -> pd.DataFrame:
    """The report rule's job: the comparison table (csv, md) and the figure, over all sessions."""
    loaded = load_site(site)
    tables = [pd.read_parquet(p) for p in readings]
    if truth:
        tables = [with_truth(r, pd.read_parquet(t)) for r, t in zip(tables, truth)]
    # Sessions apart: a series is one (gateway, beacon) within one session.
    table, outputs = [], {}
    for one in tables:
        rows, outs = compare(one, settings, loaded.target_beacons)
        table.append(rows)
        for name, out in outs.items():
            outputs.setdefault(name, []).append(out)
    first = {name: outs[0] for name, outs in outputs.items()}
    filters_figure(first["none"], first, loaded.target_beacons, dict(zip(
        [g.mac for g in loaded.gateways], loaded.gateway_names)), figure)
    summary = pooled(table, [len(t) for t in tables])
    summary.to_csv(csv, index=False)
    columns = {k: v for k, v in FILTER_COLUMNS.items() if k in summary.columns}
    title = "RSSI filters against the noise-free signal" if truth else "RSSI filters (no noise-free truth here)"
    Path(md).write_text(markdown(summary, columns, title))
    return summary


def pooled(tables: list[pd.DataFrame], weights: list[int]) -> pd.DataFrame:
    """Per-session comparison rows pooled over sessions: RMSEs as root mean squares and the
    others as means, each session weighted by its readings."""
    stacked = pd.concat([t.assign(_w=w) for t, w in zip(tables, weights)])
    out = stacked.groupby("filter", sort=False)[["method", "causal"]].first()
    w = stacked["_w"]
    for column in stacked.columns:
        if column.startswith("rmse_"):
            out[column] = np.sqrt((stacked[column] ** 2 * w).groupby(stacked["filter"], sort=False).sum()
                                  / w.groupby(stacked["filter"], sort=False).sum())
        elif column in ("lag_s", "overshoot_on_approach_db"):
            out[column] = (stacked[column] * w).groupby(stacked["filter"], sort=False).sum() / \
                w.groupby(stacked["filter"], sort=False).sum()
    return out.reset_index().round(3)
