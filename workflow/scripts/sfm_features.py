from pathlib import Path

from visrssi.core.logs import to_log_file
from visrssi.sfm import features
from visrssi.sfm.settings import FeatureSettings

with to_log_file(snakemake.log[0]):
    features.main(raw_dir=Path(snakemake.input.site).parent, session=snakemake.wildcards.session,
                  keyframes_path=snakemake.input.keyframes, database=snakemake.output.database,
                  settings=FeatureSettings.from_selected(snakemake.params.settings), num_threads=snakemake.threads)
