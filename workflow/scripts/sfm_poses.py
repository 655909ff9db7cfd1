from visrssi.core.logs import to_log_file
from visrssi.sfm import poses
from visrssi.sfm.settings import PoseSettings

# The rule's inputs name the label source (labels.smk): trajectory, truth + images, or aligned + sparse +
# keyframes + map_report.
with to_log_file(snakemake.log[0]):
    poses.main(output=snakemake.output.poses, session=snakemake.wildcards.session,
               settings=PoseSettings.from_selected(snakemake.params.settings),
               **{name: snakemake.input.get(name) for name in ("aligned", "sparse", "keyframes", "map_report", "truth", "images",
                                                       "trajectory")})
