from visrssi.dataset import interpolate
from visrssi.logs import to_log_file

with to_log_file(snakemake.log[0]):
    interpolate.main(
        windows=snakemake.input.windows,
        output=snakemake.output.filled,
        report=snakemake.output.report,
        max_gap_s=snakemake.params.settings["interpolate.max_gap_s"],
    )
