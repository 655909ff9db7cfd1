from visrssi.core.logs import to_log_file
from visrssi.dataset import plots
from visrssi.dataset.contract import SPLITS

with to_log_file(snakemake.log[0]):
    plots.main(
        inputs={name: snakemake.input[name] for name in SPLITS},
        report=snakemake.input.report,
        site=snakemake.input.site,
        histograms=snakemake.output.histograms,
        rssi_maps_png=snakemake.output.rssi_maps,
    )
