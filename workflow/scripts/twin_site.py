from visrssi.core.logs import to_log_file
from visrssi.twin import writer
from visrssi.twin.settings import TwinSiteSettings

with to_log_file(snakemake.log[0]):
    writer.main(settings=TwinSiteSettings.from_selected(snakemake.params.settings), threads=snakemake.threads,
                site_json=snakemake.output.site)
