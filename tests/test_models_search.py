"""Model selection (train.search) and augmentation: the search reads only train and val, is
reproducible from the seed, and returns the best trial so far when its time cap ends it."""

import json
import time

import numpy as np
import pandas as pd
import pytest
import torch

from visrssi.core import config
from visrssi.models import search
from visrssi.models.catalogue import MODEL_FILES
from visrssi.models.job import ModelJob
from visrssi.models.run import main
from visrssi.models.families import settings_from_config
from visrssi.models.settings import Augment, TrainSettings
from visrssi.models.train import augmented
from visrssi.testing.models_toy import write_toy_dataset

SEARCH = {"train": {"max_epochs": 2, "search": {"enabled": True, "trials": 3}}}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_toy_dataset(tmp_path_factory.mktemp("toy"), segments=5, seconds=60)


def run(name, dataset, folder, overrides=SEARCH):
    settings = config.validate(overrides)
    outputs = {key: folder / file for key, file in MODEL_FILES.items()}
    metrics = main(ModelJob.from_config(settings, name), dataset, outputs)
    return metrics, outputs


def test_the_search_tries_the_configured_settings_first_and_records_its_choice(dataset, tmp_path):
    metrics, outputs = run("gru", dataset, tmp_path)
    found = metrics["search"]
    assert found["stopped_by"] == "trials" and len(found["trials"]) == 3
    configured = config.validate({})["models"]["gru"]
    assert {k: found["trials"][0][k] for k in search.searched_keys("gru")} == \
        {k: configured[k] for k in search.searched_keys("gru")}
    best = min(found["trials"], key=lambda t: t["val_mean_m"])
    assert found["chosen"] == {k: best[k] for k in search.searched_keys("gru")}
    assert metrics["val_mean_m"] == found["val_mean_m"] == best["val_mean_m"]
    # The saved model is the chosen one: its settings carry the chosen values.
    saved = torch.load(outputs["model"], weights_only=False)["settings"]
    assert {k: saved[k] for k in found["chosen"]} == found["chosen"]
    # settings.json too, so that `visrssi locate` windows the input as the chosen model was trained
    recorded = json.loads(outputs["settings"].read_text())["model_settings"]
    assert {k: recorded[k] for k in found["chosen"]} == found["chosen"]


def test_the_search_never_reads_the_test_split(dataset, tmp_path):
    first, _ = run("mlp", dataset, tmp_path / "a")
    test = pd.read_parquet(dataset["test"])
    rssi = [c for c in test.columns if c.startswith("rssi_")]
    test[rssi] = np.random.default_rng(5).normal(size=(len(test), len(rssi))).astype(np.float32)
    test[["x", "y"]] = test[["x", "y"]].to_numpy()[::-1]
    scrambled = tmp_path / "test.parquet"
    test.to_parquet(scrambled, index=False)
    second, _ = run("mlp", {**dataset, "test": scrambled}, tmp_path / "b")
    assert second["search"] == first["search"]
    assert second["test"] != first["test"]  # the scrambled test was scored, just not used to choose


def test_the_same_seed_gives_the_same_selection(dataset, tmp_path):
    first, _ = run("mlp", dataset, tmp_path / "a")
    again, _ = run("mlp", dataset, tmp_path / "b")
    assert again["search"] == first["search"]
    other = {"train": {**SEARCH["train"], "seed": 1}}
    reseeded, _ = run("mlp", dataset, tmp_path / "c", other)
    assert [t["lr"] for t in reseeded["search"]["trials"][1:]] != [t["lr"] for t in first["search"]["trials"][1:]]


def test_a_search_past_its_time_cap_returns_the_best_trial_so_far():
    settings = settings_from_config("mlp", config.validate({}))
    training = TrainSettings.from_config(config.validate({"train": {"search": {"enabled": True, "trials": 10,
                                                                           "time_cap_s": 0.5}}}))
    calls = []

    def train(candidate):
        calls.append(candidate)
        if len(calls) > 1:
            time.sleep(1.0)  # the second trial runs past the cap: no third one starts
        return (2.0 if len(calls) == 1 else 1.0), f"model {len(calls)}"

    selection = search.select("mlp", settings, training, train)
    assert len(calls) == 2
    assert selection.stopped_by == "time_cap"
    assert selection.trained == "model 2" and selection.val_mean_m == 1.0
    assert selection.chosen == {k: getattr(calls[1], k) for k in search.searched_keys("mlp")}
    assert selection.settings == calls[1] and calls[0] == settings  # the configured settings come first


def test_augmentations_are_seeded_and_keep_the_physics():
    window = torch.randn(256, 10, 5)
    std_db = torch.full((5,), 4.0)

    def draw(augment, seed=0):
        return augmented(window, augment, std_db, torch.Generator().manual_seed(seed))

    assert torch.equal(draw(Augment(0.5, 2.0, 3)), draw(Augment(0.5, 2.0, 3)))
    # Receiver dropout blanks one receiver's whole window (z = 0, its mean) in about that share.
    dropped = draw(Augment(receiver_dropout=0.5, rssi_jitter_db=0.0, time_shift_steps=0))
    blank = (dropped == 0).all(dim=1)
    assert (blank.sum(dim=1) <= 1).all() and 0.35 < blank.any(dim=1).float().mean() < 0.65
    # Jitter in dB becomes jitter / std in z-score units.
    noise = draw(Augment(receiver_dropout=0.0, rssi_jitter_db=2.0, time_shift_steps=0)) - window
    assert noise.std().item() == pytest.approx(0.5, rel=0.05)
    # A time shift lags the window: every step reads an earlier (or the first) step, in order.
    shifted = draw(Augment(receiver_dropout=0.0, rssi_jitter_db=0.0, time_shift_steps=3))
    for sample in range(20):
        lag = next(s for s in range(4) if torch.equal(shifted[sample, s:], window[sample, : 10 - s]))
        assert torch.equal(shifted[sample, :lag], window[sample, :1].expand(lag, 5))
