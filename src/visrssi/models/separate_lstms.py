"""The per-gateway LSTMs as one `nn.LSTM` per gateway, with `nets.PerGatewayLSTM`'s parameters.

The pipeline trains the fused kernel (`fused_lstm`); this form is what the tests and the throughput
benchmark compare it with, and what the ONNX export writes, since ONNX has no fused kernel."""

from __future__ import annotations

import torch
from torch import nn

from visrssi.models.nets import fc_head


class SeparatePerGatewayLSTM(nn.Module):
    """`nets.PerGatewayLSTM` as a Python loop over one `nn.LSTM` per gateway (same parameters)."""

    def __init__(self, gateways: int, hidden: int, fc_layers: int, fc_hidden: int):
        super().__init__()
        self.lstms = nn.ModuleList(nn.LSTM(1, hidden, batch_first=True) for _ in range(gateways))
        self.head = fc_head(gateways * hidden, fc_hidden, fc_layers)

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        finals = [lstm(window[:, :, g : g + 1])[1][0][-1] for g, lstm in enumerate(self.lstms)]
        return self.head(torch.cat(finals, dim=1))
