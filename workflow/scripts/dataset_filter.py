from visrssi.core.logs import to_log_file
from visrssi.dataset import filters

with to_log_file(snakemake.log[0]):
    filters.main(snakemake.input.readings, snakemake.output.filtered, snakemake.params.settings)
