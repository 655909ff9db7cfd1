"""Where a network's result moves between machines: the LSTM trained on one dataset with one
config, varying only what can differ from machine to machine (torch's thread count, the oneDNN
kernels, the order of the loss reduction) beside varying only the seed.

Prints, per variant, whether the weights after training are bit-identical to the baseline's
(1 thread, default kernels, seed 0), the epochs, and the best val and the test mean error.
Usage (on a built dataset, e.g. after `snakemake --cores 2 all`):

    .venv/bin/python benchmarks/seed_noise.py [--dataset results/dataset] [--model lstm]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from dataclasses import replace
from pathlib import Path

import torch
import yaml

from visrssi import config
from visrssi.models import run, train
from visrssi.models.evaluate import euclidean_errors
from visrssi.models.sequences import build_windows, step_seconds
from visrssi.models.train import TrainSettings

REPO_ROOT = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def summed_loss():
    """The batch loss as an explicit sum over samples divided by the count: the same value as the
    mean, reduced in another order."""
    original = torch.nn.functional.smooth_l1_loss

    def reordered(input, target, **kwargs):
        return original(input, target, reduction="none").sum(dim=1).sum() / input.numel()

    train.nn.functional.smooth_l1_loss = reordered
    try:
        yield
    finally:
        train.nn.functional.smooth_l1_loss = original


def one(name, splits, settings, training, threads, mkldnn, reorder):
    torch.backends.mkldnn.enabled = mkldnn
    with summed_loss() if reorder else contextlib.nullcontext():
        localiser, result, _, _ = run._train_neural(name, splits, settings, training, threads, None)
    test = build_windows(splits.test, settings["window_s"], step_seconds(splits.train))
    test_error = float(euclidean_errors(train.predict(localiser, test), test.labels).mean())
    return localiser.state_dict(), result, test_error


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", type=Path, default=REPO_ROOT / "results" / "dataset")
    parser.add_argument("--model", default="lstm")
    args = parser.parse_args(argv)
    settings = config.validate(yaml.safe_load((REPO_ROOT / "config.yaml").read_text()))
    training = TrainSettings.from_config(settings)
    splits = run.Splits.read(*(args.dataset / f"{p}.parquet" for p in ("train", "val", "test")))
    model = settings["models"][args.model]
    variants = [("baseline: 1 thread, oneDNN on, seed 0", 1, True, False, 0),
                ("2 threads", 2, True, False, 0), ("oneDNN kernels off", 1, False, False, 0),
                ("loss summed in another order", 1, True, True, 0),
                ("seed 1", 1, True, False, 1), ("seed 2", 1, True, False, 2)]
    base = None
    print(f"{args.model} on {args.dataset} ({len(splits.train)} train rows); torch {torch.__version__}, "
          f"oneDNN available {torch.backends.mkldnn.is_available()}")
    print("| variant | weights bit-identical to baseline | epochs | best val (m) | test mean (m) |")
    print("|---|---|---|---|---|")
    for label, threads, mkldnn, reorder, seed in variants:
        state, result, test_error = one(args.model, splits, model, replace(training, seed=seed),
                                           threads, mkldnn, reorder)
        base = base or state
        same = all(torch.equal(state[k], base[k]) for k in base)
        print(f"| {label} | {'yes' if same else 'no'} | {result.epochs} | {result.best_val_error_m:.4f} | "
              f"{test_error:.4f} |")
    print(f"\nload average (1/5/15 min): {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
