from visrssi.core.logs import to_log_file
from visrssi.report import ablation
from visrssi.report.settings import AblationSettings

with to_log_file(snakemake.log[0]):
    ablation.main(metrics=list(snakemake.input.metrics), csv=snakemake.output.csv, md=snakemake.output.md,
                  plot=snakemake.output.plot, settings=AblationSettings.from_selected(snakemake.params.settings))
