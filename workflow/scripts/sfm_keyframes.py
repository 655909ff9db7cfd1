from pathlib import Path

from visrssi.core.logs import to_log_file
from visrssi.sfm import keyframes
from visrssi.sfm.settings import KeyframeSettings

with to_log_file(snakemake.log[0]):
    keyframes.main(images_table=snakemake.input.images, session_dir=Path(snakemake.input.image_dir).parent,
                   site_path=snakemake.input.site, output=snakemake.output.keyframes,
                   settings=KeyframeSettings.from_selected(snakemake.params.settings))
