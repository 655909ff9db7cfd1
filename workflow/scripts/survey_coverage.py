from visrssi.dataset.contract import SPLITS
from visrssi.core.logs import to_log_file
from visrssi.survey import coverage

with to_log_file(snakemake.log[0]):
    coverage.main(
        splits={name: snakemake.input[name] for name in SPLITS},
        site=snakemake.input.site,
        table=snakemake.output.table,
        figure=snakemake.output.figure,
        settings=coverage.CoverageSettings.from_selected(snakemake.params.settings),
    )
