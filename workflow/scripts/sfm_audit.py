from visrssi.logs import to_log_file
from visrssi.sfm.audit import audit

with to_log_file(snakemake.log[0]):
    audit(snakemake.input.poses, snakemake.input.truth, snakemake.input.keyframes, snakemake.wildcards.session,
          snakemake.output.summary, snakemake.output.errors)
