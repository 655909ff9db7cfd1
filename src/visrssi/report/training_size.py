"""The note under the model table: is the training set large enough for the networks to be judged?

Written as reStructuredText, which the table's report caption includes: a warning when the
networks trained on fewer windows than the accuracy benchmark shows they need.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from visrssi.models.catalogue import display_name
from visrssi.models.families import NEURAL
from visrssi.report.settings import AblationSettings

# The accuracy benchmark (docs/measurements/models.md, benchmarks/accuracy.py, measured
# 2026-12-13: 14 twin sessions x 10 min, patrol walk, per-gateway LSTMs): with 3437 training windows
# (25 % of 13748) they beat KNN (1.92 m against 2.02 m), with all 13748 they reach 0.59 x KNN.
BEATS_KNN_FROM_WINDOWS = 3437
BENCHMARK_WINDOWS = 13748
BENCHMARK_RATIO = 0.59


def training_size_note(models: pd.DataFrame, ablation: pd.DataFrame, ablation_model: str) -> str:
    """`models`: the model table (results/report/models.csv); `ablation`: the ablation table."""
    ablation = ablation.sort_values("train_percent", kind="stable")
    first, full = ablation.iloc[0], ablation.iloc[-1]
    windows = int(full["train_samples"])
    networks = models[models["key"].isin(NEURAL)]
    if networks.empty:
        return "No network was trained in this run.\n"
    best = networks.loc[networks["mean_m"].idxmin()]
    knn = models.loc[models["key"] == "knn", "mean_m"]
    versus = f" and {best['mean_m'] / knn.iloc[0]:.2f} x KNN ({knn.iloc[0]:.2f} m)" if len(knn) else ""
    here = (f"Here the networks trained on {windows} windows; the best, {best['model']}, reached "
            f"{best['mean_m']:.2f} m{versus}. This run's ablation of the {display_name(ablation_model)} "
            f"goes from {first['mean_m']:.2f} m with {int(first['train_samples'])} windows "
            f"({int(first['train_percent'])} %) to {full['mean_m']:.2f} m with {windows}.")
    benchmark = (f"In the accuracy benchmark (docs/measurements/models.md, 14 twin sessions of 10 min) the per-gateway LSTMs "
                 f"beat KNN from {BEATS_KNN_FROM_WINDOWS} training windows ({BEATS_KNN_FROM_WINDOWS * 100 // BENCHMARK_WINDOWS} % "
                 f"of {BENCHMARK_WINDOWS}) and reached {BENCHMARK_RATIO} x KNN with all {BENCHMARK_WINDOWS}.")
    if windows >= BEATS_KNN_FROM_WINDOWS:
        return f"{here} {benchmark}\n"
    text = (f"**Too little training data for the networks.** {here} {benchmark} The networks' rows "
            f"therefore say how little data there is, not how well the method works: record more or "
            f"longer sessions (``twin.sessions``, ``twin.duration_s``, or more recordings) before "
            f"comparing them with KNN.")
    return ".. warning::\n\n   " + text + "\n"


def main(models_csv: Path | str, ablation_csv: Path | str, settings: AblationSettings, out: Path | str) -> str:
    note = training_size_note(pd.read_csv(models_csv), pd.read_csv(ablation_csv), settings.model)
    Path(out).write_text(note)
    print(note)
    return note
