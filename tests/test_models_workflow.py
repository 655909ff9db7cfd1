"""The model and report rules through real Snakemake, on a toy dataset standing in for results/dataset."""

import shutil
import subprocess
import sys

import pandas as pd
import pytest

from models_toy import write_toy_dataset
from visrssi.models.catalogue import MODEL_FILES, MODELS
from visrssi.paths import REPO_ROOT

pytestmark = pytest.mark.e2e
RULES = ["train", "ablation", "report_models", "report_ablation"]
REPORT = ["models.csv", "models.md", "rec_curves.png", "ablation.csv", "ablation.md", "ablation.png"]


def snakemake(workdir, *args):
    command = [sys.executable, "-m", "snakemake", "-s", str(REPO_ROOT / "Snakefile"), "-d", str(workdir),
               "--configfile", str(REPO_ROOT / "config.yaml"), str(workdir / "fast.yaml"), *args]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]


@pytest.fixture(scope="module")
def workflow(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("models_workflow")
    (workdir / "results" / "dataset").mkdir(parents=True)
    (workdir / "data" / "raw").mkdir(parents=True)
    paths = write_toy_dataset(workdir / "results" / "dataset", segments=5, seconds=60)
    shutil.move(paths["site"], workdir / "data" / "raw" / "site.json")
    (workdir / "fast.yaml").write_text("train: {max_epochs: 1}\nevaluate: {ablation_percents: [50, 100]}\n")
    targets = [f"results/report/{name}" for name in REPORT]
    snakemake(workdir, "--cores", "2", "--allowed-rules", *RULES, "--", *targets)
    snakemake(workdir, "--allowed-rules", *RULES, "--report", "report.html", "--", *targets)
    return workdir


def test_every_model_and_ablation_share_writes_every_artifact(workflow):
    folders = [workflow / "results" / "models" / name for name in MODELS]
    folders.append(workflow / "results" / "ablation" / "train_50")
    for folder in folders:
        for file in MODEL_FILES.values():
            assert (folder / file).stat().st_size > 0, folder / file
        assert (workflow / "results" / "logs" / "train").is_dir()


def test_the_tables_list_every_model_and_share(workflow):
    table = pd.read_csv(workflow / "results" / "report" / "models.csv")
    assert list(table["key"]) == list(MODELS)
    assert table.loc[table["key"] == "knn", "vs_knn"].item() == 1.0
    ablation = pd.read_csv(workflow / "results" / "report" / "ablation.csv")
    assert list(ablation["train_percent"]) == [50, 100]
    assert ablation["train_samples"].iloc[0] < ablation["train_samples"].iloc[1]
    assert "± " in (workflow / "results" / "report" / "models.md").read_text()


def test_the_html_report_holds_the_model_figures(workflow):
    html = (workflow / "report.html").read_text(errors="replace")
    for name in ("rec_curves.png", "models.csv", "ablation.png"):
        assert name in html
