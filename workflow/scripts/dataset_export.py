from visrssi.core.logs import to_log_file
from visrssi.dataset import export
from visrssi.dataset.contract import SPLITS

with to_log_file(snakemake.log[0]):
    export.main(
        inputs={name: snakemake.input[name] for name in SPLITS},
        poses=list(snakemake.input.poses),
        fill_reports=list(snakemake.input.fill_reports),
        csv={name: snakemake.output[name] for name in SPLITS},
        stats=snakemake.output.stats,
        settings=export.ExportSettings.from_selected(snakemake.params.settings),
    )
