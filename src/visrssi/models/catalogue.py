"""Every model name the `models` config section accepts, in table order (no torch import, so the
Snakefile can read it cheaply)."""

from __future__ import annotations

# The artifacts of one model job, by output key (DVC: metrics.json are metrics, rec.csv plots).
MODEL_FILES = {"model": "model.pt", "metrics": "metrics.json", "timing": "timing.json",
               "predictions": "predictions.parquet", "rec": "rec.csv", "settings": "settings.json"}
# Table order; the error is the original work's test mean (Puglisi et al. 2022, Table 4.2).
MODELS = {
    "knn": ("KNN", 1.99),
    "centroid": ("Centroid (training mean)", None),
    "mlp": ("MLP", 1.80),
    "rnn": ("RNN", 1.32),
    "gru": ("GRU", 1.28),
    "lstm": ("LSTM", 1.25),
    "bigru": ("BiGRU", 1.84),
    "bilstm": ("BiLSTM", 1.60),
    "per_gateway_lstm": ("Per-gateway LSTMs", 1.17),
    "transformer": ("Transformer", None),
    "geometric": ("Log-distance trilateration", None),
    "gaussian_process": ("Gaussian process", None),
    "random_forest": ("Random forest", None),
}


def display_name(name: str) -> str:
    return MODELS[name][0]


def original_error_m(name: str) -> float | None:
    return MODELS[name][1]
