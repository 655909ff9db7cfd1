from visrssi.dataset import card
from visrssi.core.logs import to_log_file

with to_log_file(snakemake.log[0]):
    card.main(
        site=snakemake.input.site,
        parse=list(snakemake.input.parse),
        poses=list(snakemake.input.poses),
        split=snakemake.input.split,
        stats=snakemake.input.stats,
        coverage=snakemake.input.coverage,
        drift=snakemake.input.drift,
        audits=list(snakemake.input.audits),
        card=snakemake.output.card,
        settings=card.CardSettings.from_selected(snakemake.params.settings),
    )
