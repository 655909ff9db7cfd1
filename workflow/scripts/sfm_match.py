from visrssi.core.logs import to_log_file
from visrssi.sfm import matching
from visrssi.sfm.settings import MatchSettings

with to_log_file(snakemake.log[0]):
    matching.main(features_db=snakemake.input.features, keyframes_path=snakemake.input.keyframes,
                  session=snakemake.wildcards.session, database=snakemake.output.database,
                  pairs_path=snakemake.output.pairs, settings=MatchSettings.from_selected(snakemake.params.settings),
                  num_threads=snakemake.threads)
