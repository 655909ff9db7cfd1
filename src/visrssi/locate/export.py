"""`visrssi export MODEL_DIR`: a trained network with its normalisation as one ONNX file.

The graph takes raw windows, RSSI in dBm shaped (batch, steps, gateways) with the gateways in the
order of the `gateways` metadata entry, and returns (batch, 2) positions in site metres: the training
split's z-score, the network and its label scaling are all inside, so onnxruntime on a robot, a
gateway hub or a phone needs nothing of this repository. The fused per-gateway LSTMs (a hand-written
loop ONNX cannot express) are exported as the equivalent separate `nn.LSTM`s, which map to ONNX's
LSTM operator.
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

import torch
from torch import nn

from visrssi.locate.model import LocatingModel
from visrssi.models import nets
from visrssi.models.families import NEURAL
from visrssi.models.folder import ModelFolderError
from visrssi.models.separate_lstms import SeparatePerGatewayLSTM
from visrssi.models.train import Localiser


OPSET = 17
INPUT, OUTPUT = "rssi_dbm", "xy_m"


class PortableLocaliser(nn.Module):
    """Raw RSSI windows (dBm) -> metres: z-score with the training statistics, then the localiser."""

    def __init__(self, localiser: Localiser, norm: dict, columns: list[str]):
        super().__init__()
        self.localiser = localiser
        self.register_buffer("rssi_mean", torch.tensor([norm["mean"][c] for c in columns], dtype=torch.float32))
        self.register_buffer("rssi_std", torch.tensor([norm["std"][c] for c in columns], dtype=torch.float32))

    def forward(self, rssi_dbm: torch.Tensor) -> torch.Tensor:
        return self.localiser((rssi_dbm - self.rssi_mean) / self.rssi_std)


def separate_lstms(fused: nets.PerGatewayLSTM) -> SeparatePerGatewayLSTM:
    """The same per-gateway LSTMs as one `nn.LSTM` each (the fused state dict is theirs stacked)."""
    groups, four_hidden, _ = fused.lstms.weight_ih.shape
    hidden = four_hidden // 4
    fc_layers = sum(isinstance(m, nn.Linear) for m in fused.head)
    fc_hidden = fused.head[0].out_features if fc_layers > 1 else hidden
    separate = SeparatePerGatewayLSTM(groups, hidden, fc_layers, fc_hidden)
    with torch.no_grad():
        for g, lstm in enumerate(separate.lstms):
            for name in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
                getattr(lstm, f"{name}_l0").copy_(getattr(fused.lstms, name)[g])
    separate.head.load_state_dict(fused.head.state_dict())
    return separate


def portable(model: LocatingModel) -> PortableLocaliser:
    if model.name not in NEURAL:
        raise ModelFolderError(f"{model.folder}: '{model.name}' is not a network (export covers {', '.join(NEURAL)})")
    localiser = model.localiser
    if isinstance(localiser.net, nets.PerGatewayLSTM):
        localiser = Localiser(separate_lstms(localiser.net), localiser.target_mean, localiser.target_std)
    return PortableLocaliser(localiser, model.recorded.norm, model.columns).eval()


def export_onnx(model: LocatingModel, output: Path | str) -> Path:
    """Write the model's portable graph to `output`, with what a user needs to feed it as metadata."""
    import onnx

    network = portable(model)
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    steps = model.checkpoint["steps"]
    example = torch.zeros(1, steps, len(model.columns))
    with warnings.catch_warnings():  # the TorchScript-based exporter warns about its own deprecation
        warnings.simplefilter("ignore")
        torch.onnx.export(network, (example,), str(output), input_names=[INPUT], output_names=[OUTPUT],
                          dynamic_axes={INPUT: {0: "batch"}, OUTPUT: {0: "batch"}}, opset_version=OPSET,
                          dynamo=False)
    graph = onnx.load(str(output))
    meta = {"model": model.name, "gateways": json.dumps([c.removeprefix("rssi_") for c in model.columns]),
            "steps": str(steps), "step_s": str(model.recorded.step_s), "site": model.site.name,
            "input": f"{INPUT}: (batch, steps, gateways) RSSI in dBm, oldest step first",
            "output": f"{OUTPUT}: (batch, 2) x, y in site metres"}
    onnx.helper.set_model_props(graph, meta)
    onnx.save(graph, str(output))
    return output


def _main(args: argparse.Namespace) -> int:
    try:
        model = LocatingModel(args.model_dir)
        output = export_onnx(model, args.output or model.folder / "model.onnx")
    except ModelFolderError as err:
        raise SystemExit(f"visrssi export: {err}") from None
    print(f"{output}: {model.name}, input {INPUT} (batch, {model.checkpoint['steps']}, {len(model.columns)}) dBm")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "export", help="export a trained network with its normalisation to ONNX",
        description="Write a model folder's network, z-score included, as ONNX (docs/locate.md).")
    parser.add_argument("model_dir", type=Path, help="a trained neural model folder")
    parser.add_argument("-o", "--output", type=Path, help="default: MODEL_DIR/model.onnx")
    parser.set_defaults(func=_main)
