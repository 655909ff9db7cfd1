from pathlib import Path

from visrssi.core.logs import to_log_file
from visrssi.twin.settings import TwinSessionSettings
from visrssi.twin.writer import write_session

with to_log_file(snakemake.log[0]):
    write_session(
        settings=TwinSessionSettings.from_selected(snakemake.params.settings),
        session=snakemake.wildcards.session,
        raw_dir=Path(snakemake.output.session).parents[2],  # <raw>/sessions/<s>/session.json
        threads=snakemake.threads,
    )
