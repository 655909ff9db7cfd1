from visrssi.core.logs import to_log_file
from visrssi.dataset.settings import DriftSettings
from visrssi.survey import drift

with to_log_file(snakemake.log[0]):
    drift.main(
        filled=list(snakemake.input.filled),
        windows=list(snakemake.input.windows),
        sessions_csv=snakemake.output.sessions,
        summary=snakemake.output.summary,
        figure=snakemake.output.figure,
        settings=DriftSettings.from_selected(snakemake.params.settings),
    )
