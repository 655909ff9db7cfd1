from visrssi.core.logs import to_log_file
from visrssi.sfm import align
from visrssi.sfm.settings import AlignSettings

with to_log_file(snakemake.log[0]):
    align.main(sparse_dir=snakemake.input.sparse, locations_path=snakemake.input.locations,
               keyframes_path=snakemake.input.keyframes, session=snakemake.wildcards.session,
               aligned_dir=snakemake.output.aligned, report_path=snakemake.output.report,
               settings=AlignSettings.from_selected(snakemake.params.settings))
