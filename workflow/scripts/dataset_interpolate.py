from visrssi.core.logs import to_log_file
from visrssi.dataset import interpolate

with to_log_file(snakemake.log[0]):
    interpolate.main(
        windows=snakemake.input.windows,
        output=snakemake.output.filled,
        report=snakemake.output.report,
        settings=interpolate.InterpolateSettings.from_selected(snakemake.params.settings),
    )
