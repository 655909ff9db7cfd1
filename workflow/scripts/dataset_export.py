from visrssi.core.logs import to_log_file
from visrssi.dataset import export
from visrssi.dataset.contract import PARTS

with to_log_file(snakemake.log[0]):
    export.main(
        inputs={name: snakemake.input[name] for name in PARTS},
        poses=list(snakemake.input.poses),
        fill_reports=list(snakemake.input.fill_reports),
        data={name: snakemake.output[f"data_{name}"] for name in PARTS},
        csv={name: snakemake.output[f"csv_{name}"] for name in PARTS},
        site=snakemake.input.site,
        locations=snakemake.input.locations,
        site_out=snakemake.output.site_out,
        locations_out=snakemake.output.locations_out,
        stats=snakemake.output.stats,
        settings=export.ExportSettings.from_selected(snakemake.params.settings),
        publish=export.PublishSettings.from_selected(snakemake.params.settings),
    )
