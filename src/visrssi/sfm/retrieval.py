"""Image retrieval on a session's own SIFT features: which images look most like a given one.

No vocabulary tree can be downloaded, so each session builds its own: a `pycolmap.VisualIndex`
(visual words with Hamming embedding, COLMAP's vocabulary-tree retrieval) trained on an even sample
of the descriptors already in the features database. pycolmap's `VocabTreePairGenerator` then
indexes every image and ranks them for each query image. The match step uses it to match each
reference image only with the keyframes that look like it, and for loop closures (docs/sfm.md).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pycolmap

log = logging.getLogger(__name__)

# Descriptors the vocabulary is trained on, taken evenly from every image: a 30-minute session
# holds about 3.7 million, and k-means on all of them would cost more than matching.
TRAINING_DESCRIPTORS = 200_000
# Hamming-embedding length of COLMAP's vocabulary trees.
EMBEDDING_DIM = 64
# k-means of the visual words: one round of 10 iterations (pycolmap: 3 of 100). On a tiny twin
# session this trained 1024 words in 6.4 CPU s instead of 231 s for 4096 words at pycolmap's, and
# ranked the keyframes that verify with each reference image as well (docs/sfm.md, "Retrieval").
KMEANS = {"num_iterations": 10, "num_rounds": 1}


def build_vocabulary(database: Path | str, path: Path | str, num_words: int, seed: int, num_threads: int) -> None:
    """Train a vocabulary of `num_words` visual words on the database's descriptors; write it to `path`.
    k-means draws from COLMAP's process-wide generator, so without seeding it a second build in one
    process gave other words (and other pairs) than the first."""
    db = pycolmap.Database.open(database)
    try:
        image_ids = sorted(image.image_id for image in db.read_all_images())
        per_image = max(TRAINING_DESCRIPTORS // max(len(image_ids), 1), 1)
        sample = []
        for image_id in image_ids:
            descriptors = db.read_descriptors(image_id).data
            step = max(len(descriptors) // per_image, 1)
            sample.append(descriptors[::step][:per_image])
    finally:
        db.close()
    sample = np.concatenate(sample).astype(np.float32)
    num_words = min(num_words, len(sample) // 39)  # faiss wants at least 39 points per word
    log.info("training a %d-word vocabulary on %d descriptors", num_words, len(sample))
    pycolmap.set_random_seed(seed)
    index = pycolmap.VisualIndex.create(sample.shape[1], EMBEDDING_DIM)
    options = pycolmap.VisualIndex.BuildOptions(num_visual_words=num_words, num_threads=num_threads, **KMEANS)
    index.build(options, pycolmap.FeatureDescriptorsFloat(pycolmap.FeatureExtractorType.SIFT, sample))
    index.write(path)


def most_similar(database: Path | str, vocabulary: Path | str, queries: list[str],
                 num_images: int) -> dict[str, list[str]]:
    """For each query image (database name), the `num_images` other images of the database that
    look most like it, most similar first. On one thread: pycolmap's ranking on two threads gave
    another order in 4 of 8 repeats on the same vocabulary, and so other pairs."""
    db = pycolmap.Database.open(database)
    try:
        names = {image.image_id: image.name for image in db.read_all_images()}
        ids = {name: image_id for image_id, name in names.items()}
        options = pycolmap.VocabTreePairingOptions(vocab_tree_path=Path(vocabulary), num_images=num_images + 1,
                                                   num_threads=1)
        generator = pycolmap.VocabTreePairGenerator(options, db, [ids[name] for name in queries])
        ranked: dict[str, list[str]] = {name: [] for name in queries}
        for query_id, other_id in generator.all_pairs():
            if other_id != query_id and len(ranked[names[query_id]]) < num_images:
                ranked[names[query_id]].append(names[other_id])
    finally:
        db.close()
    return ranked
