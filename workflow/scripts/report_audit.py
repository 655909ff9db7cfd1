from visrssi.core.logs import to_log_file
from visrssi.report import audit

with to_log_file(snakemake.log[0]):
    audit.main(summary_path=snakemake.input.summary, errors_path=snakemake.input.errors, out=snakemake.output.plot)
