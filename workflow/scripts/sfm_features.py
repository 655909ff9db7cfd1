from pathlib import Path

from visrssi.logs import to_log_file
from visrssi.sfm.features import extract

with to_log_file(snakemake.log[0]):
    extract(Path(snakemake.input.site).parent, snakemake.wildcards.session, snakemake.input.keyframes,
            snakemake.output.database, snakemake.params.settings, snakemake.threads)
