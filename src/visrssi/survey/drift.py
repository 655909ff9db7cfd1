"""The drift step: the radio map's drift between sessions (dataset/drift.py), as a table, a summary and
a figure."""

from __future__ import annotations

from visrssi.dataset import drift
from visrssi.dataset.settings import DriftSettings
from visrssi.survey import plots


def main(filled: list[str], windows: list[str], sessions_csv: str, summary: str, figure: str,
         settings: DriftSettings) -> None:
    sessions = drift.main(filled=filled, windows=windows, sessions_csv=sessions_csv, summary=summary,
                          settings=settings)
    plots.drift_figure(sessions, figure)
