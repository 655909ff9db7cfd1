"""The note under the model table: can this run's networks be judged?

Written as reStructuredText, which the table's report caption includes, from the same model table
(results/report/models.csv) it sits beside, the ablation table and split.json: a warning when a
network did not beat the centroid (the training mean) on val, when val or test lie largely where
train has no data, or when the networks trained on fewer windows than the accuracy benchmark shows
they need.
"""

from __future__ import annotations

import json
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
# Below this share of its rows in cells that train visits, a held-out split mostly asks the models
# to extrapolate, and its errors say more about the split than about the models.
COVERED_ENOUGH = 0.9


def _over_seeds(row: pd.Series) -> str:
    return f"{row['seed_mean_m']:.2f} ± {row['seed_spread_m']:.2f} m over {int(row['seeds'])} seeds"


def training_size_note(models: pd.DataFrame, ablation: pd.DataFrame, ablation_model: str,
                       coverage: dict[str, float]) -> str:
    """`models`: the model table (models.csv); `ablation`: the ablation table; `coverage`:
    split.json's `train_coverage` (per held-out split, the share of rows in cells train visits)."""
    ablation = ablation.sort_values("train_percent", kind="stable")
    first, full = ablation.iloc[0], ablation.iloc[-1]
    windows = int(full["train_samples"])
    networks = models[models["key"].isin(NEURAL)]
    if networks.empty:
        return "No network was trained in this run.\n"
    best = networks.loc[networks["seed_mean_m"].idxmin()]
    versus = f" ({best['vs_knn']:.2f} x KNN)" if pd.notna(best["vs_knn"]) else ""
    sentences = [f"Here the networks trained on {windows} windows; the best on test, {best['model']}, "
                 f"reached {_over_seeds(best)}{versus}."]
    leader = models.loc[models["seed_mean_m"].idxmin()]
    if leader["key"] not in NEURAL:
        sentences.append(f"{leader['model']} is better still ({_over_seeds(leader)}).")
    unlearned = networks[networks["beats_centroid_val"] == False]  # noqa: E712  (None: no centroid row)
    if len(unlearned):
        sentences.append(f"{', '.join(unlearned['model'])} did not beat the centroid (the training mean) on "
                         "val: they learned nothing the table can rank.")
    sentences.append(f"This run's ablation of the {display_name(ablation_model)} goes from "
                     f"{first['seed_mean_m']:.2f} ± {first['seed_spread_m']:.2f} m with {int(first['train_samples'])} "
                     f"windows ({int(first['train_percent'])} %) to {full['seed_mean_m']:.2f} ± "
                     f"{full['seed_spread_m']:.2f} m with {windows} (mean ± spread over seeds).")
    sentences.append("Of the val windows {:.0f} % and of the test windows {:.0f} % lie in cells that train "
                     "visits (split.json, train_coverage).".format(100 * coverage["val"], 100 * coverage["test"]))
    sentences.append(f"In the accuracy benchmark (docs/measurements/models.md, 14 twin sessions of 10 min) the "
                     f"per-gateway LSTMs beat KNN from {BEATS_KNN_FROM_WINDOWS} training windows "
                     f"({BEATS_KNN_FROM_WINDOWS * 100 // BENCHMARK_WINDOWS} % of {BENCHMARK_WINDOWS}) and reached "
                     f"{BENCHMARK_RATIO} x KNN with all {BENCHMARK_WINDOWS}.")
    here = " ".join(sentences)
    reasons = []
    if windows < BEATS_KNN_FROM_WINDOWS:
        reasons.append("**Too little training data for the networks.**")
    if len(unlearned):
        reasons.append("**Some networks did not learn.**")
    if min(coverage.values()) < COVERED_ENOUGH:
        reasons.append("**Val or test lie where train has no data.**")
    if not reasons:
        return f"{here}\n"
    text = (f"{' '.join(reasons)} {here} The networks' rows therefore say how little or how unevenly "
            f"spread the data are, not how well the method works: record more or longer sessions over the "
            f"whole floor (``twin.sessions``, ``twin.duration_s``, or more recordings) before comparing them "
            f"with KNN.")
    return ".. warning::\n\n   " + text + "\n"


def main(models_csv: Path | str, ablation_csv: Path | str, split_json: Path | str, settings: AblationSettings,
         out: Path | str) -> str:
    coverage = json.loads(Path(split_json).read_text())["train_coverage"]
    note = training_size_note(pd.read_csv(models_csv), pd.read_csv(ablation_csv), settings.model, coverage)
    Path(out).write_text(note)
    print(note)
    return note
