"""The report_ablation step: the ablation model's test error by training-set size, as a table and a figure."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from visrssi.models.catalogue import display_name
from visrssi.report.plots import ablation_figure
from visrssi.report.tables import ABLATION_COLUMNS, ablation_table, markdown, read_metrics
from visrssi.report.settings import AblationSettings


def main(metrics: Sequence[Path | str], csv: Path | str, md: Path | str, plot: Path | str,
         settings: AblationSettings) -> pd.DataFrame:
    table = ablation_table(read_metrics(metrics))
    table.to_csv(csv, index=False)
    Path(md).write_text(markdown(table, ABLATION_COLUMNS, f"{display_name(settings.model)}: test error by "
                                                          f"training-set size, over {int(table['seeds'].max())} seeds"))
    print(table.to_string(index=False))
    ablation_figure(table=table, model=settings.model, out=plot)
    return table
