from visrssi.logs import to_log_file
from visrssi.sfm.matching import match

with to_log_file(snakemake.log[0]):
    match(snakemake.input.features, snakemake.input.keyframes, snakemake.wildcards.session,
          snakemake.output.database, snakemake.output.pairs, snakemake.params.settings, snakemake.threads)
