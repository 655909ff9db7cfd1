"""The report_models step: the models compared on test (models.csv, models.md) and their REC curves."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from visrssi.report.plots import rec_figure
from visrssi.report.tables import MODEL_COLUMNS, markdown, model_table, read_metrics
from visrssi.report.settings import ModelTableSettings


def main(metrics: Sequence[Path | str], rec: Sequence[Path | str], csv: Path | str, md: Path | str,
         rec_png: Path | str, settings: ModelTableSettings) -> pd.DataFrame:
    """Each model's results/models/<name>/metrics.json and rec.csv -> the table and the REC figure."""
    table = model_table(read_metrics(metrics), settings.models)
    table.to_csv(csv, index=False)
    Path(md).write_text(markdown(table, MODEL_COLUMNS, "Test error of each model"))
    print(table.to_string(index=False))
    rec_figure(rec_paths={Path(p).parent.name: p for p in rec}, out=rec_png)
    return table
