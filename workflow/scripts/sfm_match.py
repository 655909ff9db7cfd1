from visrssi.core.logs import to_log_file
from visrssi.sfm.matching import match

with to_log_file(snakemake.log[0]):
    match(features_db=snakemake.input.features, keyframes_path=snakemake.input.keyframes,
          session=snakemake.wildcards.session, database=snakemake.output.database,
          pairs_path=snakemake.output.pairs, settings=snakemake.params.settings, num_threads=snakemake.threads)
