from pathlib import Path

from visrssi.logs import to_log_file
from visrssi.report.plots import rec_figure
from visrssi.report.tables import write_model_table

with to_log_file(snakemake.log[0]):
    table = write_model_table(snakemake.input.metrics, snakemake.params.settings["models"],
                              snakemake.output.csv, snakemake.output.md)
    print(table.to_string(index=False))
    rec_figure({Path(p).parent.name: p for p in snakemake.input.rec}, snakemake.output.rec)
