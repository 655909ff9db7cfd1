"""Map one chunk of a long session (chunks.py plans them): the keyframes in its time span with
every reference image, incrementally, once, the leftover keyframes registered. The map step's merge
(merge.py) keeps of each chunk only what its references and its neighbours confirm and registers
the rest afresh, which costs less than mapping a chunk twice (docs/measurements/sfm.md). So with
`sfm.fallback` a chunk is mapped globally too only as a last resort: where its references cannot
place the incremental model at all (a chunk whose few references disagree)."""

from __future__ import annotations

import json
import logging
import tempfile
import time
from pathlib import Path

import pandas as pd
import pycolmap

from visrssi.sfm import mapping
from visrssi.sfm.align import read_locations
from visrssi.sfm.chunks import Chunk
from visrssi.sfm.names import database_images, is_reference
from visrssi.sfm.settings import MapSettings

log = logging.getLogger(__name__)


def main(database: Path | str, image_root: Path | str, keyframes_path: Path | str, locations_path: Path | str,
         session: str, chunk: Chunk, sparse_dir: Path | str, report_path: Path | str, settings: MapSettings,
         num_threads: int) -> dict:
    """Map one chunk: the keyframes in its time span with every reference image, incrementally,
    and with `sfm.fallback` globally too where the references it holds cannot place the
    incremental model (`mapping.unplaced_reason`); write its largest model (an empty one where none
    forms; the merge then registers its keyframes) and a report."""
    started = time.perf_counter()
    keyframes = pd.read_parquet(keyframes_path)
    in_span = chunk.keyframes_in(keyframes)
    keyframe_names, _ = mapping.session_names(in_span, session)
    image_root, sparse_dir = Path(image_root), Path(sparse_dir)
    sparse_dir.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=sparse_dir.parent, prefix="mapping-") as work:
        work = Path(work)
        database = mapping.working_copy(Path(database), work)
        names = keyframe_names + [name for name in database_images(database) if is_reference(name)]

        def map_with(mapper: str) -> dict[int, pycolmap.Reconstruction]:
            (work / mapper).mkdir()
            return mapping.run_mapper(mapper, database, image_root, work / mapper, settings, num_threads, names)

        mapper, candidates = "incremental", []
        models, leftovers = mapping.with_leftovers(map_with(mapper), database, image_root, work / "leftovers",
                                                   settings, num_threads, names, keyframe_names)
        # Judging needs the references to align by: a chunk that holds too few of them stays as mapped.
        held = mapping.counts(mapping.largest(models)[1], set())["references"] if models else 0
        if settings.fallback and held >= settings.align.min_common_images:
            mapper, models, candidates = mapping.with_global_fallback(
                models, lambda: map_with("global"), read_locations(locations_path), in_span, session, settings.align,
                mapping.unplaced_reason)
        rec = mapping.largest(models)[1] or pycolmap.Reconstruction()
        mapping.write_model(rec, sparse_dir)
    report = {"session": session, "chunk": chunk.name, "start_s": chunk.start_s, "end_s": chunk.end_s,
              "keyframes": len(keyframe_names), "mapper": mapper,
              "models": [mapping.counts(m, set(keyframe_names)) for m in models.values()],
              "leftover_keyframes": leftovers, "candidates": candidates,
              "kept": mapping.counts(rec, set(keyframe_names)), "seconds": round(time.perf_counter() - started, 2)}
    Path(report_path).write_text(json.dumps(report, indent=2) + "\n")
    log.info("chunk %s: %s", chunk.name, report)
    return report
