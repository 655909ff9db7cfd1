from visrssi.core.logs import to_log_file
from visrssi.dataset import window

with to_log_file(snakemake.log[0]):
    window.main(
        readings=snakemake.input.readings,
        poses=snakemake.input.poses,
        site=snakemake.input.site,
        output=snakemake.output.windows,
        session=snakemake.wildcards.session,
        settings=window.WindowSettings.from_selected(snakemake.params.settings),
    )
