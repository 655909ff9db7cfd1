from visrssi.logs import to_log_file
from visrssi.sfm.poses import sfm_poses, truth_poses, write_poses

with to_log_file(snakemake.log[0]):
    if snakemake.params.settings["poses.source"] == "truth":
        table = truth_poses(snakemake.input.truth, snakemake.input.images)
    else:
        table = sfm_poses(snakemake.input.aligned, snakemake.input.keyframes, snakemake.wildcards.session,
                          snakemake.params.settings)
    write_poses(table, snakemake.output.poses)
