import pandas as pd

from visrssi.core.logs import to_log_file
from visrssi.sfm.audit import audit
from visrssi.trajectory.labels import TrajectorySettings, reference_at_images

with to_log_file(snakemake.log[0]):
    if "trajectory" in snakemake.input.keys():
        reference = "trajectory"
        truth = reference_at_images(trajectory_path=snakemake.input.trajectory,
                                    poses=pd.read_parquet(snakemake.input.poses),
                                    settings=TrajectorySettings.from_selected(snakemake.params.settings))
    else:
        reference = "truth"
        truth = pd.read_parquet(snakemake.input.truth)
    audit(snakemake.input.poses, truth, snakemake.input.keyframes, snakemake.wildcards.session,
          snakemake.output.summary, snakemake.output.errors, reference)
