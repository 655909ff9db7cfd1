"""Localisation error in metres: summary metrics, the REC curve, and the predictions table."""

from __future__ import annotations


import numpy as np
import pandas as pd



def euclidean_errors(predicted: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.asarray(predicted, np.float64) - np.asarray(truth, np.float64), axis=1)


def error_metrics(errors: np.ndarray) -> dict[str, float]:
    """Mean ± std (population), median, p90 and max of the errors, in metres, plus the count."""
    if len(errors) == 0:
        raise ValueError("no test samples to evaluate; the test split is empty")
    return {
        "mean_m": round(float(np.mean(errors)), 4),
        "std_m": round(float(np.std(errors)), 4),
        "median_m": round(float(np.median(errors)), 4),
        "p90_m": round(float(np.percentile(errors, 90)), 4),
        "max_m": round(float(np.max(errors)), 4),
        "samples": int(len(errors)),
    }


def rec_curve(errors: np.ndarray, step_m: float) -> pd.DataFrame:
    """Regression Error Characteristic: the fraction of samples with error <= each threshold.

    Thresholds run from 0 in `step_m` steps to the first one at or past the largest error, where
    the fraction is exactly 1.
    """
    if len(errors) == 0:
        raise ValueError("no errors to build a REC curve from")
    steps = int(np.ceil(np.max(errors) / step_m)) if np.max(errors) > 0 else 0
    thresholds = np.round(np.arange(steps + 1) * step_m, 6)
    thresholds[-1] = max(thresholds[-1], float(np.max(errors)))
    ordered = np.sort(errors)
    within = np.searchsorted(ordered, thresholds, side="right") / len(errors)
    return pd.DataFrame({"error_m": thresholds, "fraction": np.round(within, 6)})


def predictions_table(keys: pd.DataFrame, truth: np.ndarray, predicted: np.ndarray) -> pd.DataFrame:
    table = keys.reset_index(drop=True).copy()
    table["x"], table["y"] = truth[:, 0], truth[:, 1]
    table["x_pred"] = predicted[:, 0].astype(np.float32)
    table["y_pred"] = predicted[:, 1].astype(np.float32)
    table["error_m"] = euclidean_errors(predicted, truth).astype(np.float32)
    return table
