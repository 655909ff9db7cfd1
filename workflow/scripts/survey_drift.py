from visrssi.dataset import drift
from visrssi.core.logs import to_log_file
from visrssi.survey import plots

with to_log_file(snakemake.log[0]):
    sessions = drift.main(
        filled=list(snakemake.input.filled),
        windows=list(snakemake.input.windows),
        sessions_csv=snakemake.output.sessions,
        summary=snakemake.output.summary,
        settings=drift.DriftSettings.from_selected(snakemake.params.settings),
    )
    plots.drift_figure(sessions, snakemake.output.figure)
