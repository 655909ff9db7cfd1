from pathlib import Path

from visrssi.logs import to_log_file
from visrssi.twin.writer import twin_config, write_site

with to_log_file(snakemake.log[0]):
    raw_dir = Path(snakemake.output.site).parent
    write_site(twin_config(snakemake.params.settings), raw_dir, threads=snakemake.threads)
