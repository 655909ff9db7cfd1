from visrssi.core.logs import to_log_file
from visrssi.parse import step
from visrssi.parse.settings import ParseSettings

with to_log_file(snakemake.log[0]):
    step.main(
        payloads=snakemake.input.payloads,
        session_json=snakemake.input.session,
        site_json=snakemake.input.site,
        settings=ParseSettings.from_selected(snakemake.params.settings),
        session=snakemake.wildcards.session,
        **snakemake.output,
    )
