# Which label source each session uses, and what its SfM labels are audited against (docs/real-data.md).
# Included before sfm.smk, whose poses and audit rules read these.

from functools import cache

from visrssi.contract.sessions import TrajectoryError, find_trajectory


def session_dir(session):
    return Path(RAW) / "sessions" / session


# Each is asked once per session, not once per job and target list that needs it: a session's
# folder is looked at once per Snakemake start.
@cache
def trajectory_of(session):
    """The session's trajectory file; None for the twin, which writes its truth instead."""
    if config["source"] == "twin":
        return None
    try:
        return find_trajectory(session_dir(session))
    except TrajectoryError as err:
        raise WorkflowError(str(err)) from None


@cache
def has_images(session):
    folder = session_dir(session) / "images"
    return config["source"] == "twin" or (folder.is_dir() and any(folder.iterdir()))


@cache
def label_source(session):
    """poses.source, except that a recorded session with a trajectory and no images is labelled by
    its trajectory (SfM would have nothing to reconstruct)."""
    source = config["poses"]["source"]
    if source == "sfm" and not has_images(session) and trajectory_of(session) is not None:
        return "trajectory"
    if source == "trajectory" and config["source"] == "twin":
        raise WorkflowError(
            "poses.source: trajectory reads each recorded session's trajectory.csv, which the twin does "
            "not write; use source: recorded, or poses.source: truth for the twin's own positions"
        )
    if source == "trajectory" and trajectory_of(session) is None:
        raise WorkflowError(
            f"poses.source is trajectory, but {session_dir(session)} has no trajectory.csv or "
            "trajectory.parquet (docs/data-format.md); add one, or set poses.source: sfm"
        )
    return source


def poses_input(wildcards):
    source = label_source(wildcards.session)
    if source == "truth":
        return {"truth": f"{RAW}/truth/{wildcards.session}.parquet",
                "images": f"results/images/{wildcards.session}.parquet"}
    if source == "trajectory":
        return {"trajectory": str(trajectory_of(wildcards.session))}
    return {"aligned": f"results/sfm/{wildcards.session}/aligned",
            "sparse": f"results/sfm/{wildcards.session}/sparse",
            "keyframes": f"results/sfm/{wildcards.session}/keyframes.parquet",
            "map_report": f"results/sfm/{wildcards.session}/map.json"}


def audit_reference(wildcards):
    """What SfM labels are measured against: the twin's truth, or the session's trajectory."""
    trajectory = trajectory_of(wildcards.session)
    return {"truth": f"{RAW}/truth/{wildcards.session}.parquet"} if trajectory is None else {
        "trajectory": str(trajectory)}


def path_beside_labels(wildcards):
    """What the trajectory figure draws beside the labels: the twin's truth, or a recorded session's
    own trajectory where SfM labels it (a session labelled by its trajectory shows it as its labels)."""
    if config["source"] == "twin":
        return {"truth": f"{RAW}/truth/{wildcards.session}.parquet"}
    trajectory = trajectory_of(wildcards.session)
    if trajectory is None or label_source(wildcards.session) != "sfm":
        return {}
    return {"trajectory": str(trajectory)}


def audited_sessions():
    """Sessions labelled by SfM that have a reference to audit them against."""
    return [s for s in SESSIONS if label_source(s) == "sfm"
            and (config["source"] == "twin" or trajectory_of(s) is not None)]
