"""Build the untrained network of a neural model from its `models.<name>` settings."""

from __future__ import annotations

from typing import Any, Mapping

from torch import nn

from visrssi.models import nets
from visrssi.models.catalogue import NEURAL

_RECURRENT = {"rnn": ("rnn", False), "gru": ("gru", False), "lstm": ("lstm", False),
              "bigru": ("gru", True), "bilstm": ("lstm", True)}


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
