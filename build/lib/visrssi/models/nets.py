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


def _lstm_steps(series: torch.Tensor, weight_ih: torch.Tensor, weight_hh: torch.Tensor,
                bias: torch.Tensor, keep_steps: bool) -> tuple[torch.Tensor, ...]:
    """Advance `groups` one-layer LSTMs over scalar series (groups, steps, batch) together.

    Returns the gate activations (i, f, g, o), cells, tanh(cells) and hidden states, each
    (groups, slots, batch, .): every step's when `keep_steps` (the backward pass needs them),
    else only the last step's, computed in place. `bias` is bias_ih + bias_hh as (groups, 1, 4H).
    """
    groups, steps, batch = series.shape
    hidden = weight_hh.shape[2]
    slots = steps if keep_steps else 1
    gates = series.new_empty(groups, slots, batch, 4 * hidden)
    cells, tanh_cells, hiddens = (series.new_empty(groups, slots, batch, hidden) for _ in range(3))
    input_weight, recurrent_weight = weight_ih.transpose(1, 2), weight_hh.transpose(1, 2)
    for step in range(steps):
        now, before = (step, step - 1) if keep_steps else (0, 0)
        a, c, tanh_c = gates[:, now], cells[:, now], tanh_cells[:, now]
        torch.addcmul(bias, series[:, step, :, None], input_weight, out=a)
        if step:
            a.baddbmm_(hiddens[:, before], recurrent_weight)
        i, f, g, o = a.split(hidden, 2)
        # One sigmoid for all four gates, with tanh(z) = 2 sigmoid(2z) - 1: torch's CPU tanh is
        # about 5x slower than its sigmoid, which made it a third of the elementwise time.
        g.mul_(2)
        a.sigmoid_()
        g.mul_(2).sub_(1)
        if step:
            torch.mul(f, cells[:, before], out=c)
            c.addcmul_(i, g)
        else:
            torch.mul(i, g, out=c)
        torch.mul(c, 2, out=tanh_c).sigmoid_().mul_(2).sub_(1)
        torch.mul(o, tanh_c, out=hiddens[:, now])
    return gates, cells, tanh_cells, hiddens


class _FusedLSTMFunction(torch.autograd.Function):
    """The whole sequence as one autograd node, with a hand-written backpropagation through time.

    Autograd over the step loop records a dozen nodes a step, each saving its own operands; here
    the forward fills 4 buffers and the backward is two batched products a step (the state's and
    weight_hh's gradients) plus a small one for weight_ih and the bias.
    """

    @staticmethod
    def forward(ctx, series, weight_ih, weight_hh, bias_ih, bias_hh):
        buffers = _lstm_steps(series, weight_ih, weight_hh, (bias_ih + bias_hh).unsqueeze(1), keep_steps=True)
        ctx.save_for_backward(series, weight_ih, weight_hh, *buffers)
        return buffers[3][:, -1]

    @staticmethod
    def backward(ctx, grad_final):
        series, weight_ih, weight_hh, gates, cells, tanh_cells, hiddens = ctx.saved_tensors
        groups, steps, batch = series.shape
        hidden = weight_hh.shape[2]
        grad_gates = series.new_empty(groups, batch, 4 * hidden)  # d loss / d pre-activations, one step
        grad_i, grad_f, grad_g, grad_o = grad_gates.split(hidden, 2)
        grad_h = grad_final.contiguous()
        grad_c = torch.zeros_like(grad_h)
        # (x_t, 1) per step: one small product accumulates the grads of weight_ih and of the bias.
        series_and_one = torch.stack((series, torch.ones_like(series)), 2)
        grad_ih_and_bias = series.new_zeros(groups, 2, 4 * hidden)
        grad_hh_transposed = series.new_zeros(groups, hidden, 4 * hidden)  # the faster product layout
        grad_series = series.new_empty(groups, steps, batch) if ctx.needs_input_grad[0] else None
        for step in reversed(range(steps)):
            a = gates[:, step]
            i, f, g, o = a.split(hidden, 2)
            # h = o tanh(c): dc += dh o (1 - tanh(c)^2), and dh o tanh(c)^2 = (dh tanh(c)) h.
            torch.mul(grad_h, tanh_cells[:, step], out=grad_o)
            grad_c.addcmul_(grad_h, o).addcmul_(grad_o, hiddens[:, step], value=-1)
            # c = f c_before + i g
            torch.mul(grad_c, g, out=grad_i)
            torch.mul(grad_c, i, out=grad_g)
            if step:
                torch.mul(grad_c, cells[:, step - 1], out=grad_f)
                grad_c.mul_(f)
            else:
                grad_f.zero_()
            # Through the activations to the pre-activations (the overloads named: resolving them
            # costs more than the arithmetic at small batches).
            grad_if = grad_gates[..., : 2 * hidden]
            torch.ops.aten.sigmoid_backward.grad_input(grad_if, a[..., : 2 * hidden], grad_input=grad_if)
            torch.ops.aten.tanh_backward.grad_input(grad_g, g, grad_input=grad_g)
            torch.ops.aten.sigmoid_backward.grad_input(grad_o, o, grad_input=grad_o)
            grad_ih_and_bias.baddbmm_(series_and_one[:, step], grad_gates)
            if grad_series is not None:
                torch.bmm(grad_gates, weight_ih, out=grad_series[:, step, :, None])
            if step:
                grad_hh_transposed.baddbmm_(hiddens[:, step - 1].transpose(1, 2), grad_gates)
                grad_h = torch.bmm(grad_gates, weight_hh)
        grad_bias = grad_ih_and_bias[:, 1]
        return (grad_series, grad_ih_and_bias[:, 0, :, None], grad_hh_transposed.transpose(1, 2),
                grad_bias, grad_bias.clone())


class FusedLSTMs(nn.Module):
    """`groups` independent one-layer LSTMs over scalar series, stepped together.

    Group g reads inputs[:, :, g] with its own weights; the result equals `groups` separate
    `nn.LSTM(1, hidden)` modules (same parameters, gate order i, f, g, o and initialisation; the
    state-dict tensors are theirs stacked). Each time step is one batched product for all groups,
    and training runs the whole sequence as one autograd node with its own backward pass
    (`_FusedLSTMFunction`); without grad mode only the latest step is kept.
    """

    def __init__(self, groups: int, hidden: int):
        super().__init__()
        self.weight_ih = nn.Parameter(torch.empty(groups, 4 * hidden, 1))
        self.weight_hh = nn.Parameter(torch.empty(groups, 4 * hidden, hidden))
        self.bias_ih = nn.Parameter(torch.empty(groups, 4 * hidden))
        self.bias_hh = nn.Parameter(torch.empty(groups, 4 * hidden))
        bound = 1.0 / math.sqrt(hidden)
        for weight in self.parameters():
            nn.init.uniform_(weight, -bound, bound)

    @torch.no_grad()
    def load_separate(self, lstms: list[nn.LSTM]) -> None:
        """Copy the weights of one-layer `nn.LSTM(1, hidden)`s, one per group."""
        for name in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
            getattr(self, name).copy_(torch.stack([getattr(m, f"{name}_l0") for m in lstms]))

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        """inputs (batch, steps, groups) -> final hidden states (groups, batch, hidden)."""
        series = inputs.permute(2, 1, 0)
        if torch.is_grad_enabled():
            return _FusedLSTMFunction.apply(series, self.weight_ih, self.weight_hh, self.bias_ih, self.bias_hh)
        bias = (self.bias_ih + self.bias_hh).unsqueeze(1)
        return _lstm_steps(series, self.weight_ih, self.weight_hh, bias, keep_steps=False)[3][:, 0]


class PerGatewayLSTM(nn.Module):
    """One LSTM per gateway over its own RSSI history; the final states, concatenated, feed an MLP."""

    def __init__(self, gateways: int, hidden: int, fc_layers: int, fc_hidden: int):
        super().__init__()
        self.lstms = FusedLSTMs(gateways, hidden)
        self.head = fc_head(gateways * hidden, fc_hidden, fc_layers)

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        final = self.lstms(window)  # (gateways, batch, hidden)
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
