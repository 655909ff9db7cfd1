# The chunk plan of each long session (sfm/chunks.py), made before the DAG: the map_chunk jobs and
# the map job's merge (sfm.smk) read it. Included after labels.smk, whose session_dir it uses.

from functools import cache

from visrssi.sfm.chunks import plan, recorded, twin_recording
from visrssi.sfm.settings import KeyframeSettings, MapSettings


@cache
def chunk_plan(session):
    """The session's chunks by name ({} where it is mapped in one piece): from the twin's config,
    or a recorded session's session.json and images, before any job runs (sfm/chunks.py)."""
    recording = twin_recording(config["twin"]) if config["source"] == "twin" else recorded(session_dir(session))
    chunks = plan(recording, KeyframeSettings.from_config(config), MapSettings.from_config(config))
    return {chunk.name: chunk for chunk in chunks}


def chunk_models(wildcards):
    return {"chunks": [f"results/sfm/{wildcards.session}/chunks/{name}" for name in chunk_plan(wildcards.session)]}


def chunk_spans(wildcards):
    """Each chunk's [name, start_s, end_s]: a param, so a changed plan reruns the merge."""
    return [[c.name, c.start_s, c.end_s] for c in chunk_plan(wildcards.session).values()]
