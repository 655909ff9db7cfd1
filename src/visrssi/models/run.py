"""One model job: fit on train (choosing k or the epoch on val), score on test, write the artifacts.

Artifacts per model folder: model.pt (everything needed to predict again), metrics.json (small,
DVC metrics, identical for the same config and seed), timing.json (machine-dependent seconds),
predictions.parquet (one row per test sample), rec.csv (DVC plot) and settings.json (the model's own
and the input settings, norm.json and site.json the model was trained with, for `visrssi locate`).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from pathlib import Path
from typing import Mapping

import numpy as np
import torch

from visrssi.contract.site import load_site
from visrssi.models import folder as recorded
from visrssi.models import seeds, tracking
from visrssi.models.evaluate import error_metrics, euclidean_errors, predictions_table, rec_curve
from visrssi.models.families import family
from visrssi.models.fitting import Fitted, Splits
from visrssi.models.job import ModelJob
from visrssi.models.sequences import gateway_columns, step_seconds
from visrssi.models.settings import TrackSettings

log = logging.getLogger(__name__)


def evaluation_blocks(fitted: Fitted, track_settings: TrackSettings, walls: np.ndarray) -> tuple[dict, dict]:
    """metrics.json's `seeds`, `ensemble` and `tracked` blocks, and the tracker's checkpoint entry.

    `tracked` runs the map-aware filter over each seed's val and test estimates, its measurement sd
    fitted on that seed's val errors, so it compares with `seeds` seed by seed."""
    val_truth, test_truth = fitted.val.labels, fitted.test.labels
    seed_list = [r.seed for r in fitted.runs]
    blocks = {}
    if len(fitted.runs) > 1:
        blocks["seeds"] = seeds.summary(val_truth, test_truth, {"val": [r.val for r in fitted.runs],
                                                                "test": [r.test for r in fitted.runs]}, seed_list)
        val_mean, test_mean = seeds.ensemble(fitted.runs)
        blocks["ensemble"] = {"val_mean_m": round(float(euclidean_errors(val_mean, val_truth).mean()), 4),
                              "test": error_metrics(euclidean_errors(test_mean, test_truth))}
    sds = [tracking.measurement_sd(r.val, val_truth) for r in fitted.runs]
    tracked = {split: [tracking.track(getattr(fitted, split).keys, getattr(r, split), track_settings, walls, sd)
                       for r, sd in zip(fitted.runs, sds)] for split in ("val", "test")}
    blocks["tracked"] = seeds.summary(val_truth, test_truth, tracked, seed_list)
    blocks["tracked"]["measurement_sd_m"] = [round(float(v), 4) for v in sds[0]]
    return blocks, {"measurement_sd_m": sds[0].tolist(), "settings": dataclasses.asdict(track_settings)}


def main(job: ModelJob, dataset: Mapping[str, Path | str], outputs: Mapping[str, Path | str],
         threads: int = 1, train_percent: float = 100) -> dict:
    """Fit model `job.name` with its `models.<name>` settings and write outputs["model"], ["metrics"],
    ["timing"], ["predictions"], ["rec"], and ["settings"] with the job's input sections."""
    name = job.name
    started = time.perf_counter()
    splits = Splits.read(dataset["train"], dataset["val"], dataset["test"], train_percent, job.training.seed)
    fitted = family(name).fit(name, splits, job.model, job.training, dataset, threads)
    errors = euclidean_errors(fitted.predicted, fitted.test.labels)
    site = load_site(dataset["site"])
    walls = tracking.wall_segments(site.floor_plan.walls if site.floor_plan else ())
    blocks, tracker = evaluation_blocks(fitted, job.tracking, walls)
    metrics = {"model": name, "train_percent": train_percent, "test": error_metrics(errors), **fitted.details,
               **blocks}
    timing = {**fitted.timing, "job_seconds": round(time.perf_counter() - started, 3)}
    for path in outputs.values():
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    # fitted.settings are a search's choice where it ran, else the configured ones.
    torch.save({"model": name, "settings": dataclasses.asdict(fitted.settings),
                "gateways": gateway_columns(splits.train), "train_percent": train_percent, "tracker": tracker,
                **fitted.checkpoint}, outputs["model"])
    Path(outputs["metrics"]).write_text(json.dumps(metrics, indent=2, sort_keys=True, allow_nan=False) + "\n")
    Path(outputs["timing"]).write_text(json.dumps(timing, indent=2, sort_keys=True, allow_nan=False) + "\n")
    predictions_table(fitted.test.keys, fitted.test.labels, fitted.predicted).to_parquet(
        outputs["predictions"], index=False)
    rec_curve(errors, job.evaluation.rec_step_m).to_csv(outputs["rec"], index=False)
    if "settings" in outputs:
        recorded.write(recorded.model_settings(name, fitted.settings, job.inputs, step_seconds(splits.train),
                                               dataset["norm"], dataset["site"]), outputs["settings"])
    log.info("%s: test %s", name, metrics["test"])
    return metrics
