from visrssi.core.logs import to_log_file
from visrssi.dataset import split
from visrssi.dataset.contract import PARTS

with to_log_file(snakemake.log[0]):
    split.main(
        filled=list(snakemake.input.filled),
        outputs={name: snakemake.output[name] for name in PARTS},
        report=snakemake.output.report,
        settings=split.SplitSettings.from_selected(snakemake.params.settings),
    )
