from visrssi.core.logs import to_log_file
from visrssi.twin import writer
from visrssi.twin.settings import TwinSessionSettings

with to_log_file(snakemake.log[0]):
    writer.main(settings=TwinSessionSettings.from_selected(snakemake.params.settings), threads=snakemake.threads,
                session_json=snakemake.output.session, session=snakemake.wildcards.session)
