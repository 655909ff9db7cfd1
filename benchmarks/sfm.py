"""SfM benchmark: per-stage times, workflow overhead against bare pycolmap, incremental vs global.

1. On one default twin session: the time of each SfM step as the workflow runs it (the same
   package functions the rules call), and the same pycolmap work as bare calls with the same
   settings (same images, same pairs, same options); the ratio is the workflow's overhead
   (goal <= 1.05). Snakemake's own job start-up is not included; see docs/sfm.md.
2. Incremental against global mapping over the first 150, 300 and 600 keyframes of one long twin
   session (features and matches computed once; each mapper run picks its images), with the
   registered count and the alignment RMSE. Incremental runs stop at --time-limit seconds.
3. With --determinism only: features, match and map of the default session on 1 thread (what
   sfm.deterministic does) against 2 threads, and whether two 1-thread runs repeat to the byte.

    .venv/bin/python benchmarks/sfm.py [--sizes 150 300 600] [--time-limit 600] [--skip-default]
                                       [--skip-mappers | --mappers incremental global]
    .venv/bin/python benchmarks/sfm.py --determinism

Twin data is generated under benchmarks/out/sfm/ on the first run and reused after.
"""

from __future__ import annotations

import argparse
import filecmp
import json
import logging
import shutil
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pycolmap

from visrssi.core import config
from visrssi.parse import parse_session
from visrssi.parse.settings import ParseSettings
from visrssi.sfm import align, features, keyframes, mapping, matching, poses
from visrssi.sfm.names import database_images, in_database, is_reference
from visrssi.sfm.settings import (AlignSettings, FeatureSettings, KeyframeSettings, MapSettings, MatchSettings,
                                  PoseSettings)
from visrssi.twin import writer
from visrssi.twin.settings import TwinSessionSettings

OUT = Path(__file__).parent / "out" / "sfm"
THREADS = 2


class Stopwatch(dict):
    """Wall and CPU seconds (all threads of this process) per stage. The 2 cores are often shared
    with other jobs, so the ratios use CPU time, which another job's load does not inflate."""

    def run(self, name, fn, *args, **kwargs):
        wall, cpu = time.perf_counter(), time.process_time()
        result = fn(*args, **kwargs)
        self[name] = (time.perf_counter() - wall, time.process_time() - cpu)
        return result


def twin_data(name: str, overrides: dict) -> tuple[dict, Path, Path]:
    """A twin raw folder with session s01 and its parse image table, generated once."""
    raw = OUT / name / "raw"
    cfg = config.load(overrides={"raw_dir": str(raw), **overrides})
    images = OUT / name / "images_s01.parquet"
    if not images.exists():
        shutil.rmtree(raw, ignore_errors=True)
        print(f"generating twin data in {raw} ...", flush=True)
        twin = TwinSessionSettings.from_config(cfg)
        writer.write_site(twin, raw, threads=THREADS)
        writer.write_session(twin, "s01", raw, threads=THREADS)
        session = raw / "sessions" / "s01"
        result = parse_session(session / "payloads.jsonl", session / "session.json", raw / "site.json",
                               ParseSettings.from_config(cfg))
        result.images.to_parquet(images, index=False)
    return cfg, raw, images


def matched(cfg: dict, raw: Path, images: Path, work: Path, threads: int) -> Stopwatch:
    """The keyframes, features and match steps into `work`, as the rules call them."""
    kf = work / "keyframes.parquet"
    watch = Stopwatch()
    watch.run("keyframes", keyframes.main, images_table=images, session_dir=raw / "sessions/s01",
              site_path=raw / "site.json", output=kf, settings=KeyframeSettings.from_config(cfg))
    watch.run("features", features.main, raw_dir=raw, session="s01", keyframes_path=kf,
              database=work / "features.db", settings=FeatureSettings.from_config(cfg), num_threads=threads)
    watch.run("match", matching.main, features_db=work / "features.db", keyframes_path=kf, session="s01",
              database=work / "database.db", pairs_path=work / "pairs.txt", settings=MatchSettings.from_config(cfg),
              num_threads=threads)
    return watch


def workflow_steps(cfg: dict, raw: Path, images: Path, work: Path, threads: int = THREADS) -> Stopwatch:
    """The SfM steps exactly as the rules call them, with the settings objects the rules build."""
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    kf = work / "keyframes.parquet"
    watch = matched(cfg, raw, images, work, threads)
    watch.run("map", mapping.main, database=work / "database.db", image_root=raw, keyframes_path=kf,
              locations_path=raw / "reference/locations.txt", session="s01", sparse_dir=work / "sparse",
              report_path=work / "map.json", settings=MapSettings.from_config(cfg), num_threads=threads)
    watch.run("align", align.main, sparse_dir=work / "sparse", locations_path=raw / "reference/locations.txt",
              keyframes_path=kf, session="s01", aligned_dir=work / "aligned", report_path=work / "align.json",
              settings=AlignSettings.from_config(cfg))
    watch.run("poses", poses.main, output=work / "poses.parquet", session="s01",
              settings=PoseSettings.from_config(cfg), aligned=work / "aligned", sparse=work / "sparse", keyframes=kf)
    return watch


def bare_pycolmap(cfg: dict, raw: Path, names: list[str], pairs: Path, work: Path) -> Stopwatch:
    """The same pycolmap work with the same settings, and nothing else."""
    shutil.rmtree(work, ignore_errors=True)
    (work / "models").mkdir(parents=True)
    database = work / "database.db"
    camera = json.loads((raw / "site.json").read_text()).get("camera")
    watch = Stopwatch()

    def extract():
        pycolmap.Database.open(database).close()
        pycolmap.import_images(database, raw, camera_mode=pycolmap.CameraMode.SINGLE, image_names=names,
                               options=features.reader_options(camera))
        pycolmap.extract_features(database, raw, image_names=names, camera_mode=pycolmap.CameraMode.SINGLE,
                                  reader_options=features.reader_options(camera),
                                  extraction_options=features.extraction_options(
                                      FeatureSettings.from_config(cfg), THREADS),
                                  device=pycolmap.Device.cpu)

    watch.run("features", extract)
    watch.run("match", pycolmap.match_image_pairs, database, matching_options=matching.matching_options(THREADS),
              pairing_options=pycolmap.ImportedPairingOptions(match_list_path=pairs),
              verification_options=matching.verification_options(cfg["sfm"]["seed"]), device=pycolmap.Device.cpu)
    options = mapping.incremental_options(MapSettings.from_config(cfg), THREADS, camera is not None, names)
    models = watch.run("map", pycolmap.incremental_mapping, database, raw, work / "models", options)
    rec = mapping.largest(models)[1]
    locations = align.read_locations(raw / "reference/locations.txt")

    def align_and_write():
        registered = [n for n in locations if rec.find_image_with_name(n) is not None]
        sim3 = pycolmap.align_reconstruction_to_locations(
            rec, registered, np.array([locations[n] for n in registered]), cfg["align"]["min_common_images"],
            align.ransac_options(AlignSettings.from_config(cfg)))
        rec.transform(sim3)
        (work / "aligned").mkdir()
        rec.write(work / "aligned")

    watch.run("align", align_and_write)
    return watch


def stage_table(ours: Stopwatch, bare: Stopwatch) -> None:
    print(f"\n{'stage':<10} {'workflow wall/cpu s':>20} {'bare wall/cpu s':>16} {'cpu ratio':>9}")
    for stage, (wall, cpu) in ours.items():
        if stage in bare:
            print(f"{stage:<10} {wall:>10.2f}/{cpu:<9.2f} {bare[stage][0]:>8.2f}/{bare[stage][1]:<7.2f} "
                  f"{cpu / bare[stage][1]:>9.3f}")
        else:
            print(f"{stage:<10} {wall:>10.2f}/{cpu:<9.2f} {'-':>16} {'-':>9}")
    wall, cpu = (sum(v[i] for v in ours.values()) for i in (0, 1))
    bare_wall, bare_cpu = (sum(v[i] for v in bare.values()) for i in (0, 1))
    print(f"{'total':<10} {wall:>10.2f}/{cpu:<9.2f} {bare_wall:>8.2f}/{bare_cpu:<7.2f} {cpu / bare_cpu:>9.3f}"
          "  (goal <= 1.05)")


def default_session() -> None:
    cfg, raw, images = twin_data("default", {})
    ours = workflow_steps(cfg, raw, images, OUT / "default" / "workflow")
    work = OUT / "default" / "workflow"
    kf = pd.read_parquet(work / "keyframes.parquet")
    names = features.session_images(kf, "s01", FeatureSettings.from_config(cfg))
    names += features.reference_images(raw, (cfg["twin"]["camera"]["width"], cfg["twin"]["camera"]["height"]))
    bare = bare_pycolmap(cfg, raw, names, work / "pairs.txt", OUT / "default" / "bare")
    report = json.loads((work / "map.json").read_text())
    print(f"default twin session s01: {report['keyframes']} keyframes, {report['kept']['keyframes']} registered, "
          f"{report['references']} references ({report['kept']['references']} registered), mapper {report['mapper']}")
    stage_table(ours, bare)


def determinism_cost() -> None:
    """One thread against two for features, match and map on one default session, and whether the
    poses (and the databases) repeat. sfm.deterministic now keeps only map on one thread; features
    and match give the same bytes on any number (docs/sfm.md, "Determinism")."""
    cfg, raw, images = twin_data("default", {})
    runs = {threads: workflow_steps(cfg, raw, images, OUT / "default" / f"threads{threads}", threads)
            for threads in (THREADS, 1)}
    print(f"\n{'stage':<10} {THREADS} threads wall/cpu s {'1 thread wall/cpu s':>20} {'wall ratio':>10} {'cpu ratio':>9}")
    for stage in ("features", "match", "map"):
        (wall2, cpu2), (wall1, cpu1) = runs[THREADS][stage], runs[1][stage]
        print(f"{stage:<10} {wall2:>11.2f}/{cpu2:<9.2f} {wall1:>10.2f}/{cpu1:<9.2f} {wall1 / wall2:>10.3f} {cpu1 / cpu2:>9.3f}")
    totals = {t: [sum(runs[t][s][i] for s in ("features", "match", "map")) for i in (0, 1)] for t in runs}
    print(f"{'total':<10} {totals[THREADS][0]:>11.2f}/{totals[THREADS][1]:<9.2f} {totals[1][0]:>10.2f}/"
          f"{totals[1][1]:<9.2f} {totals[1][0] / totals[THREADS][0]:>10.3f} {totals[1][1] / totals[THREADS][1]:>9.3f}")
    again = OUT / "default" / "threads1-again"
    workflow_steps(cfg, raw, images, again, 1)
    first = pd.read_parquet(OUT / "default" / "threads1" / "poses.parquet")
    same = first.equals(pd.read_parquet(again / "poses.parquet")) and all(
        filecmp.cmp(OUT / "default" / "threads1" / name, again / name, shallow=False)
        for name in ("features.db", "database.db"))
    print(f"1 thread, run twice: poses and databases {'identical' if same else 'DIFFER'}")


def mapper_comparison(sizes: list[int], time_limit: float, mappers: list[str]) -> None:
    longest = max(sizes)
    name = f"long{longest}"
    cfg, raw, images = twin_data(name, {"twin": {"duration_s": float(longest + 5)}})
    work = OUT / name / "workflow"
    kf_path = work / "keyframes.parquet"
    if not (work / "database.db").exists():
        work.mkdir(parents=True, exist_ok=True)
        watch = matched(cfg, raw, images, work, THREADS)
        print("long session, features and matching once (wall/cpu s): "
              + ", ".join(f"{k} {wall:.1f}/{cpu:.1f}" for k, (wall, cpu) in watch.items()))
    kf = pd.read_parquet(kf_path)
    key_names = [in_database("s01", i) for i in kf.loc[kf["keyframe"]].sort_values("t")["image"]]
    references = [n for n in database_images(work / "database.db") if is_reference(n)]
    locations = align.read_locations(raw / "reference/locations.txt")
    settings, gate = MapSettings.from_config(cfg), AlignSettings.from_config(cfg)
    print(f"\n{'keyframes':>9} {'mapper':<12} {'wall s':>8} {'cpu s':>8} {'registered':>10} {'ref RMSE m':>10}")
    for size in sizes:
        names = key_names[:size] + references
        for mapper in mappers:
            out = OUT / name / f"{mapper}-{size}"
            shutil.rmtree(out, ignore_errors=True)
            out.mkdir(parents=True)
            if mapper == "incremental":
                options = mapping.incremental_options(settings, THREADS, True, names)
                options.max_runtime_seconds = int(time_limit)
                run = lambda: pycolmap.incremental_mapping(work / "database.db", raw, out, options)  # noqa: E731
            else:
                run = lambda: pycolmap.global_mapping(  # noqa: E731
                    work / "database.db", raw, out, mapping.global_options(settings, THREADS, True, names))
            start, cpu = time.perf_counter(), time.process_time()
            models = run()
            seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
            rec = mapping.largest(models)[1]
            registered = sum(rec.find_image_with_name(n) is not None for n in key_names[:size]) if rec else 0
            rmse = "-"
            if rec is not None:
                try:
                    registered = align.registered_references(rec, locations, gate, "s01")
                    sim3 = pycolmap.align_reconstruction_to_locations(
                        rec, registered, np.array([locations[n] for n in registered]),
                        gate.min_common_images, align.ransac_options(gate))
                    errors = list(align.residual_m(rec, sim3, locations, registered).values()) if sim3 else []
                    rmse = f"{(sum(e * e for e in errors) / len(errors)) ** 0.5:.3f}" if errors else "failed"
                except align.AlignmentError:
                    rmse = "failed"
            stopped = " (stopped)" if mapper == "incremental" and seconds >= time_limit else ""
            print(f"{size:>9} {mapper:<12} {seconds:>8.1f} {cpu:>8.1f} {registered:>6}/{size:<3} {rmse:>10}{stopped}",
                  flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[150, 300, 600])
    parser.add_argument("--time-limit", type=int, default=600, help="incremental mapping stops after this")
    parser.add_argument("--skip-default", action="store_true")
    parser.add_argument("--skip-mappers", action="store_true")
    parser.add_argument("--determinism", action="store_true",
                        help="only the cost of sfm.deterministic (1 thread against 2) on the default session")
    parser.add_argument("--mappers", nargs="+", choices=["incremental", "global"], default=["incremental", "global"])
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    pycolmap.logging.minloglevel = 2  # glog: warnings and errors only
    if args.determinism:
        determinism_cost()
        return
    if not args.skip_default:
        default_session()
    if not args.skip_mappers:
        mapper_comparison(sorted(args.sizes), args.time_limit, args.mappers)


if __name__ == "__main__":
    main()
