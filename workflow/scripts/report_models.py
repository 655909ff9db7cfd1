from pathlib import Path

from visrssi.core.logs import to_log_file
from visrssi.report.plots import rec_figure
from visrssi.report.tables import ModelTableSettings, write_model_table

with to_log_file(snakemake.log[0]):
    table = write_model_table(
        metrics_paths=snakemake.input.metrics,
        settings=ModelTableSettings.from_selected(snakemake.params.settings),
        csv_path=snakemake.output.csv,
        md_path=snakemake.output.md,
    )
    print(table.to_string(index=False))
    rec_figure(rec_paths={Path(p).parent.name: p for p in snakemake.input.rec}, out=snakemake.output.rec)
