"""visrssi: the tools around the VisRSSI pipeline (the pipeline itself: `snakemake --cores 2 all`).

Record sessions with the robot, bring in data from other systems, keep DVC in step with the
workflow, trace where an output came from, and run the trained models on new sessions.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import sys

# Each module defines `register(subparsers)`, which adds its sub-command and sets `func`.
COMMAND_MODULES = [
    "visrssi.provenance.dvc_sync",
    "visrssi.provenance.session_folders",
    "visrssi.provenance.lineage",
    "visrssi.collector.server",
    "visrssi.collector.replay",
    "visrssi.locate.offline",
    "visrssi.locate.export",
    "visrssi.imports.table",
    "visrssi.imports.bag",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="visrssi", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {importlib.metadata.version('visrssi')}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except OSError as err:  # a path given on the command line that cannot be read or written
        reason = "no such file or directory" if isinstance(err, FileNotFoundError) else err.strerror or str(err)
        where = f"{err.filename}: " if err.filename else ""
        raise SystemExit(f"visrssi {args.command}: {where}{reason}; check the path") from None


if __name__ == "__main__":
    sys.exit(main())
