from visrssi.core.logs import to_log_file
from visrssi.dataset import filters

with to_log_file(snakemake.log[0]):
    filters.main(readings=snakemake.input.readings, output=snakemake.output.filtered,
                 settings=filters.FilterSettings.from_selected(snakemake.params.settings))
