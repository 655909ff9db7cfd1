from pathlib import Path

from visrssi.core.logs import to_log_file
from visrssi.twin.settings import TwinSiteSettings
from visrssi.twin.writer import write_site

with to_log_file(snakemake.log[0]):
    write_site(
        settings=TwinSiteSettings.from_selected(snakemake.params.settings),
        raw_dir=Path(snakemake.output.site).parent,
        threads=snakemake.threads,
    )
