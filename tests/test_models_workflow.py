"""The model and report rules in the real workflow: assertions on the shared tiny-twin run."""

import json

import pandas as pd
import pytest

from visrssi.models.catalogue import MODEL_FILES, MODELS
from visrssi.models.families import NEURAL
from visrssi.testing.project import run

pytestmark = pytest.mark.e2e
REPORT = ["models.csv", "models.md", "rec_curves.png", "ablation.csv", "ablation.md", "ablation.png"]


def test_every_model_and_ablation_share_writes_every_artifact(tiny_run):
    folders = [f"results/models/{name}" for name in MODELS]
    folders += [f"results/ablation/train_{p}" for p in (25, 50, 75)]
    for folder in folders:
        for file in MODEL_FILES.values():
            assert tiny_run.path(f"{folder}/{file}").stat().st_size > 0, f"{folder}/{file}"
    for name in REPORT:
        assert tiny_run.path(f"results/report/{name}").stat().st_size > 0, name


def test_every_model_scores_the_same_test_samples(tiny_run):
    test_rows = len(pd.read_parquet(tiny_run.path("results/normalized/test.parquet")))
    for name in MODELS:
        metrics = json.loads(tiny_run.path(f"results/models/{name}/metrics.json").read_text())
        assert metrics["test"]["samples"] == test_rows, name
        predictions = pd.read_parquet(tiny_run.path(f"results/models/{name}/predictions.parquet"))
        assert predictions["error_m"].mean() == pytest.approx(metrics["test"]["mean_m"], abs=1e-3)
        rec = pd.read_csv(tiny_run.path(f"results/models/{name}/rec.csv"))
        assert rec["fraction"].iloc[-1] == 1.0


def test_the_tables_list_every_model_and_share(tiny_run):
    table = pd.read_csv(tiny_run.path("results/report/models.csv"))
    assert list(table["key"]) == list(MODELS)
    assert table.loc[table["key"] == "knn", "vs_knn"].item() == 1.0
    # Every model but the centroid itself says whether it beat the centroid on val.
    beats = table.set_index("key")["beats_centroid_val"]
    assert pd.isna(beats["centroid"]) and beats.drop("centroid").isin([True, False]).all()
    networks = table[table["key"].isin(NEURAL)]
    assert (networks["seeds"] == 3).all() and networks["best_epochs"].str.count(",").eq(2).all()
    ablation = pd.read_csv(tiny_run.path("results/report/ablation.csv"))
    assert list(ablation["train_percent"]) == [25, 50, 75, 100]
    assert ablation["train_samples"].is_monotonic_increasing
    assert (ablation["seeds"] == 3).all() and (ablation["seed_spread_m"] >= 0).all()
    assert "± " in tiny_run.path("results/report/models.md").read_text()


def _no_constant(name):
    raise ValueError(f"{name} is not JSON")


def test_every_json_artifact_is_valid_json(tiny_run):
    paths = sorted(tiny_run.path("results").rglob("*.json"))
    assert tiny_run.path("results/dataset/split.json") in paths
    for path in paths:
        json.loads(path.read_text(), parse_constant=_no_constant)  # Infinity and NaN are not JSON
    split = json.loads(tiny_run.path("results/dataset/split.json").read_text())
    assert set(split["train_coverage"]) == {"val", "test"}
    assert all(0 <= share <= 1 for share in split["train_coverage"].values())


def test_the_html_report_holds_the_model_figures(tiny_run, tmp_path):
    report = tmp_path / "report.html"
    run(["snakemake", "--report", str(report)], tiny_run.root)
    html = report.read_text(errors="replace")
    for name in ("rec_curves.png", "models.csv", "ablation.png", "ablation.csv"):
        assert name in html
