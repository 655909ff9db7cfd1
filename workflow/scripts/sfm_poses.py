from visrssi.logs import to_log_file
from visrssi.sfm.poses import sfm_poses, truth_poses, write_poses
from visrssi.trajectory.labels import TrajectoryLabelSettings, trajectory_poses

with to_log_file(snakemake.log[0]):
    if "trajectory" in snakemake.input.keys():
        table = trajectory_poses(trajectory_path=snakemake.input.trajectory,
                                 settings=TrajectoryLabelSettings.from_selected(snakemake.params.settings))
    elif "truth" in snakemake.input.keys():
        table = truth_poses(snakemake.input.truth, snakemake.input.images)
    else:
        table = sfm_poses(snakemake.input.aligned, snakemake.input.keyframes, snakemake.wildcards.session,
                          snakemake.params.settings, snakemake.input.sparse)
    write_poses(table, snakemake.output.poses)
