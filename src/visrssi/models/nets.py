"""The neural localisers, and `build_net` to make one from its `models.<name>` settings. Each maps a
window (batch, steps, gateways) to normalised (x, y)."""

from __future__ import annotations

import torch
from torch import nn

from visrssi.models.fused_lstm import FusedLSTMs
from visrssi.models.settings import NetSettings

RECURRENT_CELLS = {"rnn": nn.RNN, "gru": nn.GRU, "lstm": nn.LSTM}


def fc_head(in_features: int, hidden: int, layers: int, out_features: int = 2) -> nn.Sequential:
    """`layers` Linear layers (ReLU between them) ending in the (x, y) output."""
    modules: list[nn.Module] = []
    width = in_features
    for _ in range(layers - 1):
        modules += [nn.Linear(width, hidden), nn.ReLU()]
        width = hidden
    modules.append(nn.Linear(width, out_features))
    return nn.Sequential(*modules)


class MLP(nn.Module):
    """A fully connected network on the flattened window."""

    def __init__(self, steps: int, gateways: int, hidden: int, fc_layers: int):
        super().__init__()
        self.head = fc_head(steps * gateways, hidden, fc_layers)

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        return self.head(window.flatten(1))


class RecurrentRegressor(nn.Module):
    """An Elman RNN, GRU or LSTM (optionally bidirectional) over the window, then an FC head."""

    def __init__(self, cell: str, gateways: int, hidden: int, layers: int, fc_layers: int,
                 fc_hidden: int, bidirectional: bool = False):
        super().__init__()
        self.rnn = RECURRENT_CELLS[cell](gateways, hidden, num_layers=layers, batch_first=True,
                                         bidirectional=bidirectional)
        directions = 2 if bidirectional else 1
        self.head = fc_head(directions * hidden, fc_hidden, fc_layers)

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        _, state = self.rnn(window)
        final = state[0] if isinstance(state, tuple) else state  # LSTMs also return the cell state
        directions = 2 if self.rnn.bidirectional else 1
        # The last layer's final hidden state of each direction (backward: after reading step 0).
        return self.head(torch.cat(list(final[-directions:]), dim=1))


class PerGatewayLSTM(nn.Module):
    """One LSTM per gateway over its own RSSI history; the final states, concatenated, feed an MLP."""

    def __init__(self, gateways: int, hidden: int, fc_layers: int, fc_hidden: int):
        super().__init__()
        self.lstms = FusedLSTMs(gateways, hidden)
        self.head = fc_head(gateways * hidden, fc_hidden, fc_layers)

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        final = self.lstms(window)  # (gateways, batch, hidden)
        return self.head(final.transpose(0, 1).flatten(1))


class TransformerRegressor(nn.Module):
    """A Transformer encoder over the window (learned positions), read out at the last step."""

    def __init__(self, steps: int, gateways: int, d_model: int, heads: int, layers: int,
                 feedforward: int, dropout: float, fc_layers: int, fc_hidden: int):
        super().__init__()
        self.embed = nn.Linear(gateways, d_model)
        self.position = nn.Parameter(torch.zeros(1, steps, d_model))
        nn.init.normal_(self.position, std=0.02)
        layer = nn.TransformerEncoderLayer(d_model, heads, feedforward, dropout, batch_first=True,
                                           norm_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.head = fc_head(d_model, fc_hidden, fc_layers)

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        encoded = self.encoder(self.embed(window) + self.position[:, : window.shape[1]])
        return self.head(encoded[:, -1])


_RECURRENT = {"rnn": ("rnn", False), "gru": ("gru", False), "lstm": ("lstm", False),
              "bigru": ("gru", True), "bilstm": ("lstm", True)}


def build_net(name: str, settings: NetSettings, steps: int, gateways: int) -> nn.Module:
    """The untrained network for model `name` with its `models.<name>` settings."""
    if name == "mlp":
        return MLP(steps, gateways, settings.hidden, settings.fc_layers)
    if name in _RECURRENT:
        cell, bidirectional = _RECURRENT[name]
        return RecurrentRegressor(cell, gateways, settings.hidden, settings.layers, settings.fc_layers,
                                  settings.fc_hidden, bidirectional)
    if name == "per_gateway_lstm":
        return PerGatewayLSTM(gateways, settings.hidden, settings.fc_layers, settings.fc_hidden)
    if name == "transformer":
        return TransformerRegressor(steps, gateways, settings.d_model, settings.heads, settings.layers,
                                    settings.feedforward, settings.dropout, settings.fc_layers, settings.fc_hidden)
    raise KeyError(f"'{name}' is not a network (models/families.py lists the networks)")
