from visrssi.core.logs import to_log_file
from visrssi.report import filters

with to_log_file(snakemake.log[0]):
    table = filters.main(readings=list(snakemake.input.readings), truth=list(snakemake.input.truth),
                         site=snakemake.input.site,
                         settings=filters.FilterComparisonSettings.from_selected(snakemake.params.settings),
                         csv=snakemake.output.csv, md=snakemake.output.md, figure=snakemake.output.figure)
    print(table.to_string(index=False))
