from pathlib import Path

from visrssi.core.logs import to_log_file
from visrssi.sfm import chunk_mapping
from visrssi.sfm.chunks import Chunk
from visrssi.sfm.settings import MapSettings

with to_log_file(snakemake.log[0]):
    chunk_mapping.main(database=snakemake.input.database, image_root=Path(snakemake.input.site).parent,
                      keyframes_path=snakemake.input.keyframes, locations_path=snakemake.input.locations,
                      session=snakemake.wildcards.session,
                      chunk=Chunk(snakemake.wildcards.chunk, *snakemake.params.span), sparse_dir=snakemake.output.sparse,
                      report_path=snakemake.output.report, settings=MapSettings.from_selected(snakemake.params.settings),
                      num_threads=snakemake.threads)
