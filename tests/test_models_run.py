"""A model job end to end on the toy dataset: every artifact, reproducibly, for every model."""

import json

import numpy as np
import pandas as pd
import pytest
import torch

from visrssi.core import config
from visrssi.models.catalogue import MODEL_FILES, MODELS
from visrssi.models.job import ModelJob
from visrssi.locate.model import LocatingModel
from visrssi.models.run import main
from visrssi.models.sequences import build_windows
from visrssi.testing.models_toy import write_toy_dataset

DEFAULTS = config.validate({"train": {"max_epochs": 2}})


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_toy_dataset(tmp_path_factory.mktemp("toy"), segments=5, seconds=60)


def run(name, dataset, folder, **kwargs):
    outputs = {key: folder / file for key, file in MODEL_FILES.items()}
    metrics = main(ModelJob.from_config(DEFAULTS, name), dataset, outputs, **kwargs)
    return metrics, outputs


@pytest.mark.parametrize("name", list(MODELS))
def test_every_model_writes_every_artifact(name, dataset, tmp_path):
    metrics, outputs = run(name, dataset, tmp_path)
    assert json.loads(outputs["metrics"].read_text()) == metrics
    test = pd.read_parquet(dataset["test"])
    predictions = pd.read_parquet(outputs["predictions"])
    assert len(predictions) == len(test) == metrics["test"]["samples"]
    assert predictions["error_m"].mean() == pytest.approx(metrics["test"]["mean_m"], abs=1e-3)
    rec = pd.read_csv(outputs["rec"])
    assert list(rec.columns) == ["error_m", "fraction"] and rec["fraction"].iloc[-1] == 1.0
    assert torch.load(outputs["model"], weights_only=False)["model"] == name
    assert "job_seconds" in json.loads(outputs["timing"].read_text())


def test_a_saved_network_predicts_what_it_predicted(dataset, tmp_path):
    _, outputs = run("gru", dataset, tmp_path)
    windows = build_windows(pd.read_parquet(dataset["test"]), DEFAULTS["models"]["gru"]["window_s"])
    predictions = pd.read_parquet(outputs["predictions"])
    np.testing.assert_allclose(LocatingModel(tmp_path).predict(windows), predictions[["x_pred", "y_pred"]].to_numpy(),
                               rtol=1e-6)


def test_same_seed_gives_byte_identical_artifacts(dataset, tmp_path):
    _, first = run("per_gateway_lstm", dataset, tmp_path / "a")
    _, second = run("per_gateway_lstm", dataset, tmp_path / "b")
    for key in ("model", "metrics", "predictions", "rec"):
        assert first[key].read_bytes() == second[key].read_bytes(), key


def test_ablation_trains_on_its_share_of_the_training_rows(dataset, tmp_path):
    full, _ = run("mlp", dataset, tmp_path / "full")
    quarter, _ = run("mlp", dataset, tmp_path / "quarter", train_percent=25)
    assert quarter["train_percent"] == 25
    assert quarter["train_samples"] == round(full["train_samples"] * 0.25)
    assert quarter["test"]["samples"] == full["test"]["samples"]


def test_geometric_needs_gateway_positions(dataset, tmp_path):
    site = json.loads(dataset["site"].read_text())
    del site["gateways"][2]["position"]
    no_positions = tmp_path / "site.json"
    no_positions.write_text(json.dumps(site))
    with pytest.raises(ValueError, match=r"gw3.*position"):
        run("geometric", {**dataset, "site": no_positions}, tmp_path)


def test_seeds_give_their_mean_spread_and_ensemble(dataset, tmp_path):
    metrics, _ = run("mlp", dataset, tmp_path / "three")
    seeds = metrics["seeds"]
    assert seeds["seeds"] == [0, 1, 2] and metrics["test"]["mean_m"] == seeds["test_mean_m"][0]
    assert seeds["test"]["mean_m"] == pytest.approx(np.mean(seeds["test_mean_m"]), abs=1e-4)
    assert seeds["test"]["spread_m"] == pytest.approx(np.std(seeds["test_mean_m"], ddof=1), abs=1e-4)
    assert seeds["test"]["spread_m"] > 0  # each seed is its own draw
    # The averaged estimates are never further from the truth than the seeds are on average.
    assert metrics["ensemble"]["test"]["mean_m"] <= seeds["test"]["mean_m"] + 1e-4
    one = config.validate({"train": {"max_epochs": 2, "seeds": 1}})
    single = main(ModelJob.from_config(one, "mlp"), dataset,
                  {key: tmp_path / "one" / file for key, file in MODEL_FILES.items()})
    assert single["test"] == metrics["test"] and "seeds" not in single and "ensemble" not in single


def test_the_forest_trains_once_per_seed_and_the_gaussian_process_once(dataset, tmp_path):
    forest, _ = run("random_forest", dataset, tmp_path / "forest")
    process, _ = run("gaussian_process", dataset, tmp_path / "gp")
    assert forest["seeds"]["seeds"] == [0, 1, 2] and forest["seeds"]["test"]["spread_m"] > 0
    assert "seeds" not in process
    for metrics in (forest, process):
        assert len(metrics["tracked"]["test_mean_m"]) == len(metrics.get("seeds", {"seeds": [0]})["seeds"])


def test_a_network_pretrains_on_the_given_windows_before_the_recording(dataset, tmp_path):
    """With dataset["pretrain"] (the twin's windows) every seed trains on them first: metrics.json says
    how long, and the model it ends with is another than the one trained from scratch."""
    pretraining = config.validate({"train": {"max_epochs": 2}, "pretrain": {"max_epochs": 3, "patience": 5}})
    outputs = {key: tmp_path / "pre" / file for key, file in MODEL_FILES.items()}
    metrics = main(ModelJob.from_config(pretraining, "mlp"), {**dataset, "pretrain": dataset["train"]}, outputs)
    scratch, scratch_outputs = run("mlp", dataset, tmp_path / "scratch")
    seeds = DEFAULTS["train"]["seeds"]
    assert metrics["pretrain"]["windows"] == len(pd.read_parquet(dataset["train"]))
    assert metrics["pretrain"]["epochs"] == [3] * seeds and len(metrics["pretrain"]["best_val_mean_m"]) == seeds
    assert "pretrain" not in scratch
    assert not pd.read_parquet(outputs["predictions"]).equals(pd.read_parquet(scratch_outputs["predictions"]))
