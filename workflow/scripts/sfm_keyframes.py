from pathlib import Path

from visrssi.core.logs import to_log_file
from visrssi.sfm.keyframes import write_keyframes

with to_log_file(snakemake.log[0]):
    write_keyframes(snakemake.input.images, Path(snakemake.input.image_dir).parent, snakemake.input.site,
                    snakemake.output.keyframes, snakemake.params.settings)
