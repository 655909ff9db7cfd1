from visrssi.core.logs import to_log_file
from visrssi.survey import waypoints
from visrssi.survey.settings import CoverageSettings

with to_log_file(snakemake.log[0]):
    waypoints.main(
        coverage=snakemake.input.coverage,
        site=snakemake.input.site,
        models=snakemake.input.models,
        predictions=list(snakemake.input.predictions),
        errors_csv=snakemake.output.errors,
        waypoints_csv=snakemake.output.waypoints,
        error_figure=snakemake.output.error_figure,
        waypoint_figure=snakemake.output.waypoint_figure,
        coverage_settings=CoverageSettings.from_selected(snakemake.params.settings),
        settings=waypoints.SurveySettings.from_selected(snakemake.params.settings),
    )
