"""Throughput benchmark: the fused per-gateway LSTMs against 5 separate nn.LSTMs, and the seconds
per training epoch of every neural model at the accuracy benchmark's scale.

    .venv/bin/python benchmarks/models_throughput.py [--threads 1] [--samples 8820] [--seconds 3]

Both per-gateway variants run in the same process on the same inputs with the same weights; the
figure that matters is their ratio. They alternate in short rounds and each keeps its best round,
so a burst of load from other jobs does not land on one variant only. `products_gflop_s` is the
fused variant's rate on its recurrent products alone (3 a step in training: the forward's, the
state gradient's and weight_hh's gradient's), next to what one bare batched product of that
shape reaches: their ratio is how close the fused loop runs to the products' bound.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd
import torch
from torch import nn

from visrssi.core import config
from visrssi.models import nets, separate_lstms
from visrssi.models.families import NEURAL
from visrssi.models.sequences import Windows
from visrssi.models.families import settings_from_config
from visrssi.models.settings import PerGatewayLSTMSettings, TrainSettings
from visrssi.models.train import Localiser, train_epoch, make_deterministic
from visrssi.testing.timing import fastest_per_call

GATEWAYS = 5
# 7 sessions x 600 s x 3 target beacons x 70 % train
BENCH_TRAIN_SAMPLES = 8820


def product_flops(batch: int, width: int) -> int:
    """FLOPs of one step's recurrent product for all gateways: (batch, H) x (H, 4H) each."""
    return 2 * GATEWAYS * batch * width * 4 * width


def bare_product_gflop_s(batch: int, width: int, seconds: float) -> float:
    """GFLOP/s of one batched (gateways, batch, H) x (gateways, H, 4H) product, repeated."""
    states, weights = torch.randn(GATEWAYS, batch, width), torch.randn(GATEWAYS, width, 4 * width)
    out = torch.empty(GATEWAYS, batch, 4 * width)
    per_call = fastest_per_call(seconds, bmm=lambda: torch.bmm(states, weights, out=out))["bmm"]
    return product_flops(batch, width) / per_call / 1e9


def fused_against_separate(settings: PerGatewayLSTMSettings, batches: list[int], seconds: float) -> pd.DataFrame:
    steps, width = int(settings.window_s), settings.hidden
    rows = []
    for batch in batches:
        window, target = torch.randn(batch, steps, GATEWAYS), torch.randn(batch, 2)
        separate = separate_lstms.SeparatePerGatewayLSTM(GATEWAYS, width, settings.fc_layers, settings.fc_hidden)
        fused = nets.PerGatewayLSTM(GATEWAYS, width, settings.fc_layers, settings.fc_hidden)
        fused.lstms.load_separate(list(separate.lstms))
        fused.head.load_state_dict(separate.head.state_dict())
        for mode in ("train", "inference"):
            step_functions = {}
            for name, model in (("separate", separate), ("fused", fused)):
                optimiser = torch.optim.Adam(model.parameters(), settings.lr)

                def train_step(model=model, optimiser=optimiser):
                    loss = nn.functional.smooth_l1_loss(model(window), target)
                    optimiser.zero_grad()
                    loss.backward()
                    optimiser.step()

                @torch.no_grad()
                def infer_step(model=model):
                    model(window)

                step_functions[name] = train_step if mode == "train" else infer_step
            per_call = fastest_per_call(seconds, **step_functions)
            # No product at the first step (h = 0); training adds two per step to the forward's.
            products = (steps - 1) * product_flops(batch, width) * (3 if mode == "train" else 1)
            rows.append({"batch": batch, "mode": mode, "separate_samples_s": round(batch / per_call["separate"]),
                         "fused_samples_s": round(batch / per_call["fused"]),
                         "fused_x": round(per_call["separate"] / per_call["fused"], 2),
                         "products_gflop_s": round(products / per_call["fused"] / 1e9, 1),
                         "bare_product_gflop_s": round(bare_product_gflop_s(batch, width, seconds / 4), 1)})
    return pd.DataFrame(rows)


def seconds_per_epoch(config: dict, train: TrainSettings, samples: int) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for name in NEURAL:
        settings = settings_from_config(name, config)
        steps = int(settings.window_s)
        windows = Windows(rng.normal(size=(samples, steps, GATEWAYS)).astype(np.float32),
                          rng.uniform(0, 10, size=(samples, 2)).astype(np.float32), pd.DataFrame())
        localiser = Localiser(nets.build_net(name, settings, steps, GATEWAYS), np.full(2, 5.0), np.ones(2))
        optimiser = torch.optim.Adam(localiser.parameters(), settings.lr)
        targets = localiser.standardise(torch.from_numpy(windows.labels))
        started = time.perf_counter()
        train_epoch(localiser, optimiser, torch.from_numpy(windows.features), targets, train.batch_size,
                     train.augmentation(step_s=1.0), torch.ones(GATEWAYS), torch.Generator().manual_seed(0))
        rows.append({"model": name, "window_s": settings.window_s,
                     "parameters": sum(p.numel() for p in localiser.parameters()),
                     "s_per_epoch": round(time.perf_counter() - started, 2)})
    return pd.DataFrame(rows)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1, help="torch threads (the train rule uses 1)")
    parser.add_argument("--samples", type=int, default=BENCH_TRAIN_SAMPLES)
    parser.add_argument("--seconds", type=float, default=3.0, help="measuring time per variant and mode")
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 16, 64, 256])
    args = parser.parse_args(argv)
    make_deterministic(0, args.threads)
    defaults = config.load()
    print(f"torch {torch.__version__}, {args.threads} thread(s)\n")
    print("Per-gateway LSTMs (hidden 128, 20 steps): fused against 5 separate nn.LSTM, samples/s")
    print(fused_against_separate(settings_from_config("per_gateway_lstm", defaults), args.batches, args.seconds)
          .to_string(index=False))
    print(f"\nSeconds per training epoch at {args.samples} samples, batch {defaults['train']['batch_size']}")
    print(seconds_per_epoch(defaults, TrainSettings.from_config(defaults), args.samples).to_string(index=False))


if __name__ == "__main__":
    main()
