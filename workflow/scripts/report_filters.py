from visrssi.core.logs import to_log_file
from visrssi.report import filters

with to_log_file(snakemake.log[0]):
    table = filters.main(list(snakemake.input.readings), list(snakemake.input.truth), snakemake.input.site,
                         snakemake.params.settings, snakemake.params.settings["interpolate.max_gap_s"],
                         snakemake.output.csv, snakemake.output.md, snakemake.output.figure)
    print(table.to_string(index=False))
