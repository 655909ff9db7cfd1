from visrssi.core.logs import to_log_file
from visrssi.report import labels
from visrssi.trajectory.settings import TrajectorySettings

with to_log_file(snakemake.log[0]):
    labels.main(
        poses_path=snakemake.input.poses,
        site_path=snakemake.input.site,
        locations_path=snakemake.input.locations,
        session=snakemake.wildcards.session,
        out=snakemake.output.plot,
        truth_path=snakemake.input.get("truth"),
        trajectory_path=snakemake.input.get("trajectory"),
        settings=TrajectorySettings.from_selected(snakemake.params.settings),
    )
