"""The report's label figures and training-size note in the real workflow, on the shared tiny-twin run."""

import pytest

from visrssi.contract.sessions import twin_session_ids
from visrssi.testing.project import run

pytestmark = pytest.mark.e2e


def test_each_session_gets_its_trajectory_and_audit_figure(tiny_run):
    for session in twin_session_ids(2):
        for figure in (f"trajectories/{session}.png", f"audit/{session}.png"):
            assert tiny_run.path(f"results/report/{figure}").read_bytes()[:4] == b"\x89PNG", figure


def test_the_html_report_holds_the_label_figures_and_warns_on_the_model_table(tiny_run, tmp_path):
    note = tiny_run.path("results/report/training_size.rst").read_text()
    assert note.startswith(".. warning::")  # the tiny twin's few hundred windows are far too few
    report = tmp_path / "report.html"
    run(["snakemake", "--report", str(report)], tiny_run.root)
    html = report.read_text(errors="replace")
    assert "Too little training data for the networks" in html
    for name in ("s01.png", "s02.png", "Labels"):
        assert name in html
