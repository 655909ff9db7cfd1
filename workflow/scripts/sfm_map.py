from pathlib import Path

from visrssi.core.logs import to_log_file
from visrssi.sfm.mapping import reconstruct

with to_log_file(snakemake.log[0]):
    reconstruct(database=snakemake.input.database, image_root=Path(snakemake.input.site).parent,
                keyframes_path=snakemake.input.keyframes, locations_path=snakemake.input.locations,
                session=snakemake.wildcards.session, sparse_dir=snakemake.output.sparse,
                report_path=snakemake.output.report, settings=snakemake.params.settings,
                num_threads=snakemake.threads)
