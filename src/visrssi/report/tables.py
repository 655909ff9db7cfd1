"""The model comparison (shaped like the original Table 4.2) and the training-size ablation (4.3)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

import pandas as pd

from visrssi.core.settings import StepSettings, config_key
from visrssi.models.catalogue import display_name, original_error_m


@dataclass(frozen=True)
class ModelTableSettings(StepSettings):
    models: Mapping[str, Any]  # each model's entry, for its window


@dataclass(frozen=True)
class AblationSettings(StepSettings):
    model: str = config_key("evaluate.ablation_model")


def read_metrics(paths: Iterable[Path | str]) -> list[dict]:
    return [json.loads(Path(p).read_text()) for p in paths]


def _error_columns(test: Mapping[str, Any]) -> dict:
    return {"mean_m": test["mean_m"], "std_m": test["std_m"], "median_m": test["median_m"],
            "p90_m": test["p90_m"]}


def model_table(metrics: list[dict], models_config: Mapping[str, Any]) -> pd.DataFrame:
    """One row per model: its window, test error statistics, the ratio to KNN and the original error."""
    knn = next((m["test"]["mean_m"] for m in metrics if m["model"] == "knn"), None)
    rows = []
    for m in metrics:
        name = m["model"]
        rows.append({"model": display_name(name), "key": name,
                     "window_s": models_config[name].get("window_s"),
                     **_error_columns(m["test"]),
                     "vs_knn": round(m["test"]["mean_m"] / knn, 3) if knn else None,
                     "original_mean_m": original_error_m(name), "samples": m["test"]["samples"]})
    return pd.DataFrame(rows)


def ablation_table(metrics: list[dict]) -> pd.DataFrame:
    """One row per share of the training data, smallest first."""
    rows = [{"train_percent": m["train_percent"], "train_samples": m.get("train_samples"),
             **_error_columns(m["test"])} for m in metrics]
    return pd.DataFrame(rows).sort_values("train_percent", kind="stable").reset_index(drop=True)


def _cell(value, style: str) -> str:
    if value is None or pd.isna(value):
        return "–"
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
            else:
                cells.append(_cell(row[column], style))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


METRES = "{:.2f}"
MODEL_COLUMNS = {"model": ("Model", ""), "window_s": ("Window (s)", "{:g}"),
                 "mean_m": ("Mean ± std (m)", ""), "median_m": ("Median (m)", METRES),
                 "p90_m": ("p90 (m)", METRES), "vs_knn": ("× KNN", METRES),
                 "original_mean_m": ("Original mean (m)", METRES)}
ABLATION_COLUMNS = {"train_percent": ("Train data (%)", "{:.0f}"),
                    "train_samples": ("Train samples", "{:.0f}"), "mean_m": ("Mean ± std (m)", ""),
                    "median_m": ("Median (m)", METRES), "p90_m": ("p90 (m)", METRES)}


def write_model_table(metrics_paths, settings: ModelTableSettings, csv_path, md_path) -> pd.DataFrame:
    table = model_table(read_metrics(metrics_paths), settings.models)
    table.to_csv(csv_path, index=False)
    Path(md_path).write_text(markdown(table, MODEL_COLUMNS, "Test error of each model"))
    return table


def write_ablation_table(metrics_paths, settings: AblationSettings, csv_path, md_path) -> pd.DataFrame:
    table = ablation_table(read_metrics(metrics_paths))
    table.to_csv(csv_path, index=False)
    Path(md_path).write_text(markdown(table, ABLATION_COLUMNS,
                                      f"{display_name(settings.model)}: test error by training-set size"))
    return table
