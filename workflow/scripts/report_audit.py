from visrssi.core.logs import to_log_file
from visrssi.dataset.io import read_json
from visrssi.report.labels import audit_figure

with to_log_file(snakemake.log[0]):
    audit_figure(
        summary=read_json(snakemake.input.summary),
        errors_path=snakemake.input.errors,
        out=snakemake.output.plot,
    )
