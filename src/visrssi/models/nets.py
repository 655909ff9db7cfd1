"""The neural localisers. Each maps a window (batch, steps, gateways) to normalised (x, y)."""

from __future__ import annotations

import math

import torch
from torch import nn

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


class FusedLSTMs(nn.Module):
    """`groups` independent one-layer LSTMs, stepped together as batched matrix products.

    Group g reads inputs[..., g, :] with its own weights; the result equals `groups` separate
    `nn.LSTM(input_size, hidden)` modules (same gate order i, f, g, o and the same initialisation),
    but each time step is two `baddbmm` calls (input and recurrent projection of every group at
    once) instead of a loop over the groups.
    """

    def __init__(self, groups: int, input_size: int, hidden: int):
        super().__init__()
        self.hidden = hidden
        self.weight_ih = nn.Parameter(torch.empty(groups, 4 * hidden, input_size))
        self.weight_hh = nn.Parameter(torch.empty(groups, 4 * hidden, hidden))
        self.bias_ih = nn.Parameter(torch.empty(groups, 4 * hidden))
        self.bias_hh = nn.Parameter(torch.empty(groups, 4 * hidden))
        bound = 1.0 / math.sqrt(hidden)
        for weight in self.parameters():
            nn.init.uniform_(weight, -bound, bound)

    @torch.no_grad()
    def load_separate(self, lstms: list[nn.LSTM]) -> None:
        """Copy the weights of one-layer `nn.LSTM`s, one per group."""
        for name in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
            getattr(self, name).copy_(torch.stack([getattr(m, f"{name}_l0") for m in lstms]))

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        """inputs (batch, steps, groups, input_size) -> final hidden states (groups, batch, hidden)."""
        batch, steps, groups, _ = inputs.shape
        per_step = inputs.permute(1, 2, 0, 3)  # (steps, groups, batch, input_size)
        bias = (self.bias_ih + self.bias_hh).unsqueeze(1)
        projection = self.weight_ih.transpose(1, 2)
        recurrent = self.weight_hh.transpose(1, 2)
        h = inputs.new_zeros(groups, batch, self.hidden)
        c = inputs.new_zeros(groups, batch, self.hidden)
        for step in range(steps):
            # Projecting one step at a time keeps the working set small (the whole sequence's
            # projection is tens of MB, and page faults on it cost more than the products).
            gates = torch.baddbmm(torch.baddbmm(bias, per_step[step], projection), h, recurrent)
            i, f, g, o = gates.chunk(4, dim=2)
            c = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
            h = torch.sigmoid(o) * torch.tanh(c)
        return h


class PerGatewayLSTM(nn.Module):
    """One LSTM per gateway over its own RSSI history; the final states, concatenated, feed an MLP."""

    def __init__(self, gateways: int, hidden: int, fc_layers: int, fc_hidden: int):
        super().__init__()
        self.lstms = FusedLSTMs(gateways, 1, hidden)
        self.head = fc_head(gateways * hidden, fc_hidden, fc_layers)

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        final = self.lstms(window.unsqueeze(-1))  # (gateways, batch, hidden)
        return self.head(final.transpose(0, 1).flatten(1))


class SeparatePerGatewayLSTM(nn.Module):
    """The unfused reference: a Python loop over one `nn.LSTM` per gateway (tests, benchmarks)."""

    def __init__(self, gateways: int, hidden: int, fc_layers: int, fc_hidden: int):
        super().__init__()
        self.lstms = nn.ModuleList(nn.LSTM(1, hidden, batch_first=True) for _ in range(gateways))
        self.head = fc_head(gateways * hidden, fc_hidden, fc_layers)

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        finals = [lstm(window[:, :, g : g + 1])[1][0][-1] for g, lstm in enumerate(self.lstms)]
        return self.head(torch.cat(finals, dim=1))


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
