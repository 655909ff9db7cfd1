"""The model comparison (shaped like the original Table 4.2) and the training-size ablation (4.3)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
import pandas as pd

from visrssi.models.catalogue import display_name, original_error_m
from visrssi.models.settings import ModelSettings


def read_metrics(paths: Iterable[Path | str]) -> list[dict]:
    return [json.loads(Path(p).read_text()) for p in paths]


def _error_columns(test: Mapping[str, Any]) -> dict:
    return {"mean_m": test["mean_m"], "std_m": test["std_m"], "median_m": test["median_m"],
            "p90_m": test["p90_m"]}


def _over_seeds(m: Mapping[str, Any], split: str) -> tuple[float, float]:
    """The mean and spread over seeds of a split's mean error (one seed: its own mean, spread 0)."""
    seeded = m.get("seeds", {}).get(split)
    if seeded:
        return seeded["mean_m"], seeded["spread_m"]
    return (m["test"]["mean_m"] if split == "test" else m["val_mean_m"]), 0.0


def best_epochs(m: Mapping[str, Any]) -> str | None:
    """Each seed's best val epoch, "3, 5, 4" (None for a model trained without epochs)."""
    epochs = m.get("seed_best_epochs", [m["best_epoch"]] if "best_epoch" in m else None)
    return ", ".join(str(e) for e in epochs) if epochs else None


def _seed_columns(m: Mapping[str, Any]) -> dict:
    """The val and test means and the test spread over seeds, the seeds' count, best epochs and
    ensemble, and the map-aware tracked mean over seeds."""
    (test_mean, test_spread), (val_mean, _) = _over_seeds(m, "test"), _over_seeds(m, "val")
    return {"seed_mean_m": test_mean, "seed_spread_m": test_spread, "val_seed_mean_m": val_mean,
            "seeds": len(m.get("seeds", {}).get("seeds", [None])), "best_epochs": best_epochs(m),
            "ensemble_mean_m": m.get("ensemble", {}).get("test", {}).get("mean_m"),
            "tracked_mean_m": m.get("tracked", {}).get("test", {}).get("mean_m")}


def model_table(metrics: list[dict], models: Mapping[str, ModelSettings]) -> pd.DataFrame:
    """One row per model: its window, the first seed's test error statistics, the mean and spread
    over seeds, the ensemble and tracked errors, the ratio to KNN (of the seed means), whether it
    beats the centroid (the training mean) on val (means over seeds), its best epochs and the
    original error."""
    knn = next((_over_seeds(m, "test")[0] for m in metrics if m["model"] == "knn"), None)
    centroid = next((_over_seeds(m, "val")[0] for m in metrics if m["model"] == "centroid"), None)
    rows = []
    for m in metrics:
        name = m["model"]
        seeded = _seed_columns(m)
        beats = None if centroid is None or name == "centroid" else bool(seeded["val_seed_mean_m"] < centroid)
        rows.append({"model": display_name(name), "key": name,
                     "window_s": getattr(models[name], "window_s", None),  # the baselines have none
                     **_error_columns(m["test"]), **seeded,
                     "vs_knn": round(seeded["seed_mean_m"] / knn, 3) if knn else None,
                     "beats_centroid_val": beats,
                     "original_mean_m": original_error_m(name), "samples": m["test"]["samples"]})
    return pd.DataFrame(rows)


def method_comparison(metrics: list[dict]) -> str:
    """Markdown: per model, the val and test mean over seeds ± their spread, the seeds' ensemble,
    and the map-aware tracked estimates (mean ± spread over seeds), so that a method counts as
    better only where it gains more than the spread."""
    lines = ["| model | seeds | val ± spread | val ensemble | val tracked ± spread | test ± spread | "
             "test ensemble | test tracked ± spread |", "|---|---|---|---|---|---|---|---|"]
    for m in metrics:
        val, test = _over_seeds(m, "val"), _over_seeds(m, "test")
        ensemble = m.get("ensemble", {})
        tracked = m["tracked"]
        cells = [m["model"], str(len(m.get("seeds", {}).get("seeds", [0]))), f"{val[0]:.3f} ± {val[1]:.3f}",
                 _cell(ensemble.get("val_mean_m"), "{:.3f}"),
                 f"{tracked['val']['mean_m']:.3f} ± {tracked['val']['spread_m']:.3f}",
                 f"{test[0]:.3f} ± {test[1]:.3f}", _cell(ensemble.get("test", {}).get("mean_m"), "{:.3f}"),
                 f"{tracked['test']['mean_m']:.3f} ± {tracked['test']['spread_m']:.3f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def ablation_table(metrics: list[dict]) -> pd.DataFrame:
    """One row per share of the training data, smallest first: the test mean and spread over seeds,
    the seeds' best epochs, and the first seed's error statistics."""
    rows = [{"train_percent": m["train_percent"], "train_samples": m.get("train_samples"),
             **_seed_columns(m), **_error_columns(m["test"])} for m in metrics]
    return pd.DataFrame(rows).sort_values("train_percent", kind="stable").reset_index(drop=True)


def _cell(value, style: str) -> str:
    if value is None or pd.isna(value):
        return "–"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "**no**"
    return style.format(value) if style else str(value)


def markdown(table: pd.DataFrame, columns: Mapping[str, tuple[str, str]], title: str) -> str:
    """A GitHub-markdown table; `columns` maps a column to its (header, format). Mean and std
    share the mean's cell, as in the original tables."""
    lines = [f"# {title}", "", "| " + " | ".join(h for h, _ in columns.values()) + " |",
             "|" + "---|" * len(columns)]
    for row in table.to_dict("records"):
        cells = []
        for column, (_, style) in columns.items():
            if column == "mean_m":
                cells.append(f"{row['mean_m']:.2f} ± {row['std_m']:.2f}")
            elif column == "seed_mean_m":
                cells.append(f"{row['seed_mean_m']:.2f} ± {row['seed_spread_m']:.2f} ({row['seeds']})")
            else:
                cells.append(_cell(row[column], style))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


METRES = "{:.2f}"
MODEL_COLUMNS = {"model": ("Model", ""), "window_s": ("Window (s)", "{:g}"),
                 "seed_mean_m": ("Mean over seeds ± spread (m) (seeds)", ""),
                 "val_seed_mean_m": ("Val mean over seeds (m)", METRES),
                 "beats_centroid_val": ("Beats centroid on val", ""), "best_epochs": ("Best epoch per seed", ""),
                 "ensemble_mean_m": ("Seed ensemble (m)", METRES), "tracked_mean_m": ("Tracked (m)", METRES),
                 "mean_m": ("First seed: mean ± std (m)", ""), "median_m": ("Median (m)", METRES),
                 "p90_m": ("p90 (m)", METRES), "vs_knn": ("× KNN", METRES),
                 "original_mean_m": ("Original mean (m)", METRES)}
ABLATION_COLUMNS = {"train_percent": ("Train data (%)", "{:.0f}"),
                    "train_samples": ("Train samples", "{:.0f}"),
                    "seed_mean_m": ("Mean over seeds ± spread (m) (seeds)", ""),
                    "best_epochs": ("Best epoch per seed", ""), "mean_m": ("First seed: mean ± std (m)", ""),
                    "median_m": ("Median (m)", METRES), "p90_m": ("p90 (m)", METRES)}
