"""Model selection: an Optuna search per neural model over a small space, scored on the val split.

The caller's `train` callable fits one candidate (the model's settings, `dataclasses.replace`d with
the trial's values) on train and returns its best val error with the trained artefacts; this module
never sees the test split. The configured settings are the first trial, so a search can only
improve on them (on val). TPE is seeded by `train.seed` and every trial trains deterministically, so
the same config gives the same choice. `time_cap_s` stops new trials
from starting (a running one finishes) and the best trial so far wins.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable

import optuna

from visrssi.models.settings import NetSettings, TrainSettings

log = logging.getLogger(__name__)

LR_RANGE = (1.0e-4, 3.0e-3)
WEIGHT_DECAYS = [0.0, 1.0e-5, 1.0e-4, 1.0e-3]
WIDTHS = [32, 64, 128]
WINDOWS_S = [5, 10, 15, 20, 30]
MLP_WINDOWS_S = [1, 3, 5]
TRANSFORMER_WIDTHS = [32, 64]  # d_model; the default 4 heads divide both
DROPOUTS = [0.0, 0.1, 0.2]


def _choices(values: list, configured) -> list:
    """The candidate values with the configured one among them (so it can be the first trial)."""
    return sorted({*values, configured})


def searched_keys(name: str) -> list[str]:
    width = "d_model" if name == "transformer" else "hidden"
    return ["lr", width, "window_s", "weight_decay", *(["dropout"] if name == "transformer" else [])]


def _values(settings: NetSettings, keys: list[str]) -> dict:
    return {key: getattr(settings, key) for key in keys}


def suggest(trial: optuna.Trial, name: str, settings: NetSettings) -> dict:
    """The searched settings of model `name` for one trial: lr, width, window and regularisation."""
    low, high = min(LR_RANGE[0], settings.lr), max(LR_RANGE[1], settings.lr)
    chosen = {"lr": trial.suggest_float("lr", low, high, log=True)}
    width = "d_model" if name == "transformer" else "hidden"
    widths = TRANSFORMER_WIDTHS if name == "transformer" else WIDTHS
    chosen[width] = trial.suggest_categorical(width, _choices(widths, getattr(settings, width)))
    windows = MLP_WINDOWS_S if name == "mlp" else WINDOWS_S
    chosen["window_s"] = trial.suggest_categorical("window_s", _choices(windows, settings.window_s))
    chosen["weight_decay"] = trial.suggest_categorical(
        "weight_decay", _choices(WEIGHT_DECAYS, settings.weight_decay))
    if name == "transformer":
        chosen["dropout"] = trial.suggest_categorical("dropout", _choices(DROPOUTS, settings.dropout))
    return chosen


@dataclass
class Selection:
    settings: NetSettings  # the model's settings with the best trial's values
    chosen: dict  # the searched values of the best trial
    val_mean_m: float
    trained: Any  # what `train` returned for the best trial
    stopped_by: str  # "trials", or "time_cap" when the cap ended the search early
    seconds: float
    trials: list[dict] = field(default_factory=list)

    def summary(self) -> dict:
        """What goes in metrics.json: deterministic unless the time cap fired (then it says so)."""
        return {"chosen": self.chosen, "val_mean_m": round(self.val_mean_m, 4), "stopped_by": self.stopped_by,
                "trials": self.trials}


def select(name: str, settings: NetSettings, training: TrainSettings,
           train: Callable[[NetSettings], tuple[float, Any]]) -> Selection:
    """Search `train.search.trials` candidates of model `name`; `train(settings)` -> (val error, artefacts)."""
    search = training.search
    sampler = optuna.samplers.TPESampler(seed=training.seed, n_startup_trials=min(5, search.trials))
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    searched = searched_keys(name)
    study.enqueue_trial(_values(settings, searched))
    best: dict[str, Any] = {}
    trials: list[dict] = []

    def objective(trial: optuna.Trial) -> float:
        candidate = replace(settings, **suggest(trial, name, settings))
        error, trained = train(candidate)
        trials.append({"trial": trial.number, **_values(candidate, searched),
                       "val_mean_m": round(error, 4)})
        log.info("%s search trial %d: %s -> val %.4f m", name, trial.number, trials[-1], error)
        if not best or error < best["error"]:
            best.update(error=error, settings=candidate, trained=trained)
        return error

    started = time.perf_counter()
    study.optimize(objective, n_trials=search.trials, timeout=search.time_cap_s)
    seconds = time.perf_counter() - started
    stopped_by = "trials" if len(trials) >= search.trials else "time_cap"
    if stopped_by == "time_cap":
        log.warning("%s: the search's time cap (train.search.time_cap_s) ended it after %d of %d trials; "
                    "the best so far wins and the choice depends on the machine's speed",
                    name, len(trials), search.trials)
    return Selection(settings=best["settings"], chosen=_values(best["settings"], searched),
                     val_mean_m=best["error"], trained=best["trained"], stopped_by=stopped_by,
                     seconds=seconds, trials=trials)


