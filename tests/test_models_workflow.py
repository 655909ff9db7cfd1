"""The model and report rules in the real workflow: assertions on the shared tiny-twin run."""

import json

import pandas as pd
import pytest

from visrssi.models.catalogue import MODEL_FILES, MODELS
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
    test_rows = len(pd.read_parquet(tiny_run.path("results/dataset/test.parquet")))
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
    ablation = pd.read_csv(tiny_run.path("results/report/ablation.csv"))
    assert list(ablation["train_percent"]) == [25, 50, 75, 100]
    assert ablation["train_samples"].is_monotonic_increasing
    assert "± " in tiny_run.path("results/report/models.md").read_text()


def test_the_html_report_holds_the_model_figures(tiny_run, tmp_path):
    report = tmp_path / "report.html"
    run(["snakemake", "--report", str(report)], tiny_run.root)
    html = report.read_text(errors="replace")
    for name in ("rec_curves.png", "models.csv", "ablation.png", "ablation.csv"):
        assert name in html
