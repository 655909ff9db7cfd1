from visrssi.core.logs import to_log_file
from visrssi.report import comparison
from visrssi.report.settings import ModelTableSettings

with to_log_file(snakemake.log[0]):
    comparison.main(metrics=list(snakemake.input.metrics), rec=list(snakemake.input.rec), csv=snakemake.output.csv,
                    md=snakemake.output.md, rec_png=snakemake.output.rec,
                    settings=ModelTableSettings.from_selected(snakemake.params.settings))
