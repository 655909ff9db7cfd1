"""The model catalogue: every name the `models` config section accepts and how to build it."""

from __future__ import annotations

from typing import Any, Mapping

from torch import nn

from visrssi.models import nets

# Table order; the error is the original work's test mean (Puglisi et al. 2022, Table 4.2).
MODELS = {
    "knn": ("KNN", 1.99),
    "mlp": ("MLP", 1.80),
    "rnn": ("RNN", 1.32),
    "gru": ("GRU", 1.28),
    "lstm": ("LSTM", 1.25),
    "bigru": ("BiGRU", 1.84),
    "bilstm": ("BiLSTM", 1.60),
    "per_gateway_lstm": ("Per-gateway LSTMs", 1.17),
    "transformer": ("Transformer", None),
    "geometric": ("Log-distance trilateration", None),
}
# Models trained by gradient descent (the others are fitted in closed form or not at all).
NEURAL = ["mlp", "rnn", "gru", "lstm", "bigru", "bilstm", "per_gateway_lstm", "transformer"]
_RECURRENT = {"rnn": ("rnn", False), "gru": ("gru", False), "lstm": ("lstm", False),
              "bigru": ("gru", True), "bilstm": ("lstm", True)}


def display_name(name: str) -> str:
    return MODELS[name][0]


def original_error_m(name: str) -> float | None:
    return MODELS[name][1]


def build_net(name: str, settings: Mapping[str, Any], steps: int, gateways: int) -> nn.Module:
    """The untrained network for model `name` with its `models.<name>` settings."""
    if name == "mlp":
        return nets.MLP(steps, gateways, settings["hidden"], settings["fc_layers"])
    if name in _RECURRENT:
        cell, bidirectional = _RECURRENT[name]
        return nets.RecurrentRegressor(cell, gateways, settings["hidden"], settings["layers"],
                                       settings["fc_layers"], settings["fc_hidden"], bidirectional)
    if name == "per_gateway_lstm":
        return nets.PerGatewayLSTM(gateways, settings["hidden"], settings["fc_layers"], settings["fc_hidden"])
    if name == "transformer":
        return nets.TransformerRegressor(steps, gateways, settings["d_model"], settings["heads"],
                                         settings["layers"], settings["feedforward"], settings["dropout"],
                                         settings["fc_layers"], settings["fc_hidden"])
    raise KeyError(f"'{name}' is not a neural model (known: {', '.join(NEURAL)})")
