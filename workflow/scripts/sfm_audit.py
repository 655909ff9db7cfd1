from visrssi.core.logs import to_log_file
from visrssi.sfm import audit
from visrssi.trajectory.settings import TrajectorySettings

# The rule's inputs name the reference (labels.smk): the session's trajectory, or the twin's truth.
with to_log_file(snakemake.log[0]):
    audit.main(poses=snakemake.input.poses, keyframes=snakemake.input.keyframes, session=snakemake.wildcards.session,
               summary=snakemake.output.summary, errors=snakemake.output.errors,
               settings=TrajectorySettings.from_selected(snakemake.params.settings),
               truth=snakemake.input.get("truth"), trajectory=snakemake.input.get("trajectory"))
