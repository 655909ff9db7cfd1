"""The report_audit step: a session's label audit, its error over time and its distribution per label
source, against the targets the labels must meet."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from visrssi.dataset.io import read_json  # noqa: E402
from visrssi.report.labels import SOURCE_STYLE, save  # noqa: E402

MIN_ERROR_M = 1e-4  # errors are drawn on log axes; smaller ones (a tenth of a millimetre) sit on the floor


def main(summary_path: Path | str, errors_path: Path | str, out: Path | str) -> None:
    """The audit of one session: label error over time, and its distribution (ECDF) per source,
    with the targets the labels must meet."""
    summary = read_json(summary_path)
    errors = pd.read_parquet(errors_path)
    targets = summary["targets"]
    start = errors["t"].min()
    figure, (over_time, ecdf) = plt.subplots(1, 2, figsize=(11, 4))
    for source, style in SOURCE_STYLE.items():
        rows = errors[(errors["source"] == source) & errors["error_2d_m"].notna()]
        if rows.empty:
            continue
        over_time.scatter((rows["t"] - start) / 1e9, np.maximum(rows["error_2d_m"], MIN_ERROR_M), s=6, color=style["color"],
                          label=style["label"])
        values = np.sort(np.maximum(rows["error_2d_m"].to_numpy(), MIN_ERROR_M))
        ecdf.step(values, np.arange(1, len(values) + 1) / len(values), where="post", color=style["color"],
                  label=f"{style['label']} ({len(values)})")
    over_time.set_yscale("log")
    ecdf.set_xscale("log")
    for axes in (over_time, ecdf):
        axes.grid(alpha=0.3, which="both")
    over_time.set(xlabel="time in session (s)", ylabel="2-D label error (m)", title="error over time")
    ecdf.axvline(targets["median_2d_m_max"], color="0.3", linestyle="--", linewidth=0.8,
                 label=f"median target {targets['median_2d_m_max']} m")
    ecdf.axvline(targets["p95_2d_m_max"], color="0.3", linestyle=":", linewidth=0.8,
                 label=f"p95 target {targets['p95_2d_m_max']} m")
    ecdf.set(xlabel="2-D label error (m)", ylabel="fraction of labelled images", ylim=(0, 1.01),
             title="error distribution")
    ecdf.legend(fontsize=7, loc="lower right")
    overall = summary["error_2d"]
    stats = (f"median {overall['median_m'] * 100:.1f} cm, p95 {overall['p95_m'] * 100:.1f} cm"
             if overall["count"] else "no labelled image")
    verdict = "meets" if summary["meets_targets"] else "MISSES"
    figure.suptitle(f"{summary['session']}: {summary['registered_keyframe_fraction']:.1%} of "
                    f"{summary['keyframes']} keyframes registered, {summary['labelled_fraction']:.1%} of "
                    f"{summary['images']} images labelled; {stats}; {verdict} the targets", fontsize=10)
    figure.tight_layout()
    save(figure, out)
