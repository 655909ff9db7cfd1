from pathlib import Path

from visrssi.logs import to_log_file
from visrssi.twin.writer import twin_config, write_session

with to_log_file(snakemake.log[0]):
    raw_dir = Path(snakemake.output.session).parents[2]  # <raw>/sessions/<s>/session.json
    write_session(twin_config(snakemake.params.settings), snakemake.wildcards.session, raw_dir,
                  threads=snakemake.threads)
