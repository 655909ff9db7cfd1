from visrssi.core.logs import to_log_file
from visrssi.dataset import card
from visrssi.dataset.contract import PARTS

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
        tables={name: snakemake.input[f"data_{name}"] for name in PARTS},
        card=snakemake.output.card,
        settings=card.CardSettings.from_selected(snakemake.params.settings),
    )
