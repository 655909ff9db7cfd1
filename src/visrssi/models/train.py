"""Mini-batch training with early stopping on the validation error, deterministic from the seed.

Optional augmentations (`train.augment`) perturb each training batch the way a real recording
varies: a receiver that hears nothing for a while, RSSI fading, and a lag between the radio and
the position labels. They draw from the training generator, so they stay reproducible.
"""

from __future__ import annotations

import copy
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from visrssi.models.evaluate import euclidean_errors
from visrssi.models.sequences import Windows
from visrssi.models.settings import NetSettings, TrainSettings

INFERENCE_BATCH = 4096


@dataclass
class TrainResult:
    epochs: int
    best_epoch: int
    best_val_error_m: float
    stopped_by: str  # "max_epochs", "patience" or "time_budget"
    seconds: float
    history: list[dict] = field(default_factory=list)

    def summary(self) -> dict:
        return {"epochs": self.epochs, "best_epoch": self.best_epoch,
                "best_val_mean_m": round(self.best_val_error_m, 4), "stopped_by": self.stopped_by,
                "seconds": round(self.seconds, 2),
                "seconds_per_epoch": round(self.seconds / max(self.epochs, 1), 4)}


class Localiser(nn.Module):
    """A network that regresses standardised (x, y), with the label scaling to give metres."""

    def __init__(self, net: nn.Module, target_mean: np.ndarray, target_std: np.ndarray):
        super().__init__()
        self.net = net
        self.register_buffer("target_mean", torch.as_tensor(target_mean, dtype=torch.float32))
        self.register_buffer("target_std", torch.as_tensor(target_std, dtype=torch.float32))

    def standardise(self, positions: torch.Tensor) -> torch.Tensor:
        return (positions - self.target_mean) / self.target_std

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        return self.net(window) * self.target_std + self.target_mean


def make_deterministic(seed: int, threads: int) -> None:
    """Same seed and thread count => the same weights, batches and therefore the same metrics."""
    torch.manual_seed(seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(threads)


@torch.no_grad()
def predict(localiser: Localiser, windows: Windows) -> np.ndarray:
    localiser.eval()
    features = torch.from_numpy(windows.features)
    chunks = [localiser(features[i : i + INFERENCE_BATCH]) for i in range(0, len(windows), INFERENCE_BATCH)]
    return torch.cat(chunks).numpy() if chunks else np.zeros((0, 2), np.float32)


def augmented(window: torch.Tensor, augment: Augment, rssi_std_db: torch.Tensor,
              generator: torch.Generator) -> torch.Tensor:
    """A perturbed copy of a (batch, steps, gateways) batch of z-scored windows."""
    batch, steps, gateways = window.shape
    if augment.time_shift_steps:
        # Lag by s steps: step j reads step j - s, the earliest step repeating (as at a segment start).
        shift = torch.randint(0, augment.time_shift_steps + 1, (batch, 1), generator=generator)
        source = (torch.arange(steps)[None, :] - shift).clamp_(min=0)
        window = torch.gather(window, 1, source[:, :, None].expand(batch, steps, gateways))
    if augment.rssi_jitter_db:
        noise = torch.randn(window.shape, generator=generator) * (augment.rssi_jitter_db / rssi_std_db)
        window = window + noise
    if augment.receiver_dropout:
        dropped = torch.rand(batch, generator=generator) < augment.receiver_dropout
        receiver = torch.randint(0, gateways, (batch,), generator=generator)
        keep = torch.ones(batch, 1, gateways)
        keep[dropped.nonzero()[:, 0], 0, receiver[dropped]] = 0.0
        window = window * keep  # z = 0 is the receiver's training mean: no information
    return window


def train_epoch(localiser, optimiser, features, targets, batch_size, augment, rssi_std_db, generator) -> float:
    localiser.train()
    order = torch.randperm(len(features), generator=generator)
    total = 0.0
    for start in range(0, len(order), batch_size):
        batch = order[start : start + batch_size]
        window = features[batch]
        if augment.active:
            window = augmented(window, augment, rssi_std_db, generator)
        loss = nn.functional.smooth_l1_loss(localiser.net(window), targets[batch])
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        total += loss.item() * len(batch)
    return total / len(order)


@dataclass
class Stopping:
    """Early stopping on the val error's exponential moving average over epochs (`smoothing` is the
    weight of the past; 0 is each epoch's own error).

    On a small val one epoch's error is noisy, and its plain minimum is often a lucky epoch early in
    training whose weights do no better than the later ones on new places; the average keeps an
    epoch whose neighbours score low as well.
    """

    patience: int
    smoothing: float
    score: float | None = None
    best_score: float = math.inf
    best_epoch: int = 0

    def update(self, epoch: int, val_error: float) -> bool:
        """Take an epoch's val error; True when the epoch is the new best."""
        self.score = val_error if self.score is None else self.smoothing * self.score + (1 - self.smoothing) * val_error
        if self.score < self.best_score:
            self.best_score, self.best_epoch = self.score, epoch
            return True
        return False

    def exhausted(self, epoch: int) -> bool:
        return epoch - self.best_epoch >= self.patience


def fit(localiser: Localiser, train: Windows, val: Windows, settings: TrainSettings, model: NetSettings,
        step_s: float, desc: str = "train", rssi_std_db: np.ndarray | None = None) -> TrainResult:
    """Train until max_epochs or `patience` epochs without a better smoothed val error (`Stopping`;
    both deterministic). `best_val_error_m` is the kept epoch's own val error.

    `model` is the network's own settings (its `lr` and `weight_decay`); `step_s` the windows' time step.

    `time_budget_s` is only a safety cap: a stop by it depends on the machine's speed, so the result
    says which stop ended the run (`stopped_by`) and the caller reports it. The weights of the best
    validation epoch are restored before returning. `rssi_std_db` (per gateway, from norm.json)
    converts the jitter from dB to z-score units; without it one z unit counts as 1 dB.
    """
    if len(train) == 0 or len(val) == 0:
        raise ValueError(f"{desc}: the train split has {len(train)} samples and val {len(val)}; "
                         "both must be non-empty (lengthen the sessions or change split.fractions)")
    generator = torch.Generator().manual_seed(settings.seed)
    features = torch.from_numpy(train.features)
    targets = localiser.standardise(torch.tensor(train.labels))
    std_db = torch.tensor(rssi_std_db if rssi_std_db is not None else np.ones(features.shape[2]),
                          dtype=torch.float32)
    augment = settings.augmentation(step_s)
    optimiser = torch.optim.Adam(localiser.net.parameters(), lr=model.lr, weight_decay=model.weight_decay)
    schedule = torch.optim.lr_scheduler.StepLR(optimiser, step_size=settings.lr_halve_every, gamma=0.5)
    stopping = Stopping(settings.patience, settings.val_smoothing)
    best_error, best_state = math.inf, copy.deepcopy(localiser.state_dict())
    history: list[dict] = []
    stopped_by = "max_epochs"
    started = time.perf_counter()
    progress = tqdm(range(1, settings.max_epochs + 1), desc=desc, file=sys.stderr, mininterval=1.0)
    for epoch in progress:
        loss = train_epoch(localiser, optimiser, features, targets, settings.batch_size, augment, std_db, generator)
        schedule.step()
        val_error = float(euclidean_errors(predict(localiser, val), val.labels).mean())
        if stopping.update(epoch, val_error):
            best_error, best_state = val_error, copy.deepcopy(localiser.state_dict())
        history.append({"epoch": epoch, "loss": round(loss, 6), "val_mean_m": round(val_error, 4),
                        "val_smoothed_m": round(stopping.score, 4)})
        progress.set_postfix(loss=f"{loss:.4f}", val_m=f"{val_error:.3f}", smoothed_m=f"{stopping.score:.3f}")
        if stopping.exhausted(epoch):
            stopped_by = "patience"
            break
        if time.perf_counter() - started > settings.time_budget_s:
            stopped_by = "time_budget"
            break
    progress.close()
    localiser.load_state_dict(best_state)
    return TrainResult(epochs=len(history), best_epoch=stopping.best_epoch, best_val_error_m=best_error,
                       stopped_by=stopped_by, seconds=time.perf_counter() - started, history=history)
