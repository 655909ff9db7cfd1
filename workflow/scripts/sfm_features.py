from pathlib import Path

from visrssi.core.logs import to_log_file
from visrssi.sfm.features import extract

with to_log_file(snakemake.log[0]):
    extract(raw_dir=Path(snakemake.input.site).parent, session=snakemake.wildcards.session,
            keyframes_path=snakemake.input.keyframes, database=snakemake.output.database,
            settings=snakemake.params.settings, num_threads=snakemake.threads)
