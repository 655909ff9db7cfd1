"""Where a network's result moves between machines: one model trained on one dataset with one
config, varying only what can differ from machine to machine (torch's thread count, the oneDNN
kernels and the instruction set they and ATen's kernels use, the order of the loss reduction),
beside varying only the seed.

Each variant trains in its own process (the instruction-set variables are read when torch loads)
and prints whether its trained weights are bit-identical to the baseline's (1 thread, the CPU's
own kernels, seed 0), its epochs, best val and test mean error. Usage (on a built dataset, e.g.
after `snakemake --cores 2 all`):

    .venv/bin/python benchmarks/seed_noise.py [--dataset results/normalized] [--model lstm]
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]

# label, environment, threads, oneDNN enabled, loss reduced in another order, seed
VARIANTS = [
    ("baseline: 1 thread, this CPU's kernels, seed 0", {}, 1, True, False, 0),
    ("2 threads", {}, 2, True, False, 0),
    ("oneDNN off (ATen's own LSTM kernel)", {}, 1, False, False, 0),
    ("oneDNN limited to AVX2 (an older CPU)", {"ONEDNN_MAX_CPU_ISA": "AVX2"}, 1, True, False, 0),
    ("ATen kernels limited to AVX2", {"ATEN_CPU_CAPABILITY": "avx2"}, 1, True, False, 0),
    ("loss summed in another order", {}, 1, True, True, 0),
    ("seed 1", {}, 1, True, False, 1),
    ("seed 2", {}, 1, True, False, 2),
]


@contextlib.contextmanager
def summed_loss(train_module):
    """The batch loss as an explicit sum divided by the count: the mean's value, another order."""
    original = train_module.nn.functional.smooth_l1_loss

    def reordered(input, target, **kwargs):
        return original(input, target, reduction="none").sum(dim=1).sum() / input.numel()

    train_module.nn.functional.smooth_l1_loss = reordered
    try:
        yield
    finally:
        train_module.nn.functional.smooth_l1_loss = original


def train_one(dataset: Path, model: str, threads: int, mkldnn: bool, reorder: bool, seed: int) -> dict:
    import torch
    import yaml

    from visrssi.core import config
    from visrssi.models import neural, train
    from visrssi.models.evaluate import euclidean_errors
    from visrssi.models.sequences import build_windows, step_seconds
    from visrssi.models.families import settings_from_config
    from visrssi.models.fitting import Splits
    from visrssi.models.settings import TrainSettings

    settings = config.validate(yaml.safe_load((REPO_ROOT / "config.yaml").read_text()))
    training = replace(TrainSettings.from_config(settings), seed=seed)
    splits = Splits.read(*(dataset / f"{p}.parquet" for p in ("train", "val", "test")))
    torch.backends.mkldnn.enabled = mkldnn
    with summed_loss(train) if reorder else contextlib.nullcontext():
        model_settings = settings_from_config(model, settings)
        localiser, result, _, _ = neural.train_once(model, splits, model_settings, training, threads, None)
    test = build_windows(splits.test, model_settings.window_s, step_seconds(splits.train))
    digest = hashlib.sha256()
    for value in localiser.state_dict().values():
        digest.update(value.numpy().tobytes())
    return {"weights": digest.hexdigest(), "epochs": result.epochs, "val_m": result.best_val_error_m,
            "test_m": float(euclidean_errors(train.predict(localiser, test), test.labels).mean()),
            "capability": torch.backends.cpu.get_cpu_capability(), "train_rows": len(splits.train)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", type=Path, default=REPO_ROOT / "results" / "normalized")
    parser.add_argument("--model", default="lstm")
    parser.add_argument("--variant", type=int, help=argparse.SUPPRESS)  # one variant, in its own process
    args = parser.parse_args(argv)
    if args.variant is not None:
        _, _, threads, mkldnn, reorder, seed = VARIANTS[args.variant]
        print(json.dumps(train_one(args.dataset, args.model, threads, mkldnn, reorder, seed)))
        return 0
    print(f"{args.model} on {args.dataset}, config.yaml's settings")
    print("| variant | ATen CPU capability | weights bit-identical to baseline | epochs | best val (m) | test mean (m) |")
    print("|---|---|---|---|---|---|")
    base = None
    for number, (label, env, *_rest) in enumerate(VARIANTS):
        done = subprocess.run([sys.executable, __file__, "--dataset", str(args.dataset), "--model", args.model,
                               "--variant", str(number)], env={**os.environ, **env}, capture_output=True,
                              text=True, check=True)
        result = json.loads(done.stdout.strip().splitlines()[-1])
        base = base or result
        same = "yes" if result["weights"] == base["weights"] else "no"
        print(f"| {label} | {result['capability']} | {same} | {result['epochs']} | {result['val_m']:.4f} | "
              f"{result['test_m']:.4f} |", flush=True)
    print(f"\n{base['train_rows']} training rows; load average (1/5/15 min): "
          f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
