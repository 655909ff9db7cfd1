from visrssi.core.logs import to_log_file
from visrssi.sfm.align import align

with to_log_file(snakemake.log[0]):
    align(sparse_dir=snakemake.input.sparse, locations_path=snakemake.input.locations,
          keyframes_path=snakemake.input.keyframes, session=snakemake.wildcards.session,
          aligned_dir=snakemake.output.aligned, report_path=snakemake.output.report,
          settings=snakemake.params.settings)
