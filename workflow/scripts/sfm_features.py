from visrssi.logs import to_log_file
from visrssi.sfm.features import extract

with to_log_file(snakemake.log[0]):
    extract(snakemake.params.raw_dir, snakemake.wildcards.session, snakemake.input.keyframes,
            snakemake.output.database, snakemake.params.settings, snakemake.threads)
