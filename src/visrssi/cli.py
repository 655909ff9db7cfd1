"""visrssi: the tools around the VisRSSI pipeline (the pipeline itself: `snakemake --cores 2 all`).

Record sessions with the robot, bring in data from other systems, keep DVC in step with the
workflow, trace where an output came from, and run the trained models on new sessions.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import sys

# Each module defines `register(subparsers)`, which adds its sub-commands and sets `func`. Only the
# module of the command given is imported: the others pull in torch, pandas and aiohttp, seconds of
# start-up for every `visrssi run-job` and `visrssi dvc-sync --check` that a `dvc repro` runs.
COMMAND_MODULES = {
    "dvc-sync": "visrssi.provenance.dvc_sync",
    "run-job": "visrssi.provenance.run_job",
    "code-digests": "visrssi.provenance.code_digests",
    "add-session": "visrssi.provenance.session_folders",
    "remove-session": "visrssi.provenance.session_folders",
    "lineage": "visrssi.provenance.lineage",
    "collect": "visrssi.collector.server",
    "replay": "visrssi.collector.replay",
    "locate": "visrssi.locate.offline",
    "export": "visrssi.locate.export",
    "import-table": "visrssi.imports.table",
    "trajectory-from-bag": "visrssi.imports.bag",
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser with every command, or with only `command` when it is one of them."""
    parser = argparse.ArgumentParser(prog="visrssi", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {importlib.metadata.version('visrssi')}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    modules = [COMMAND_MODULES[command]] if command in COMMAND_MODULES else COMMAND_MODULES.values()
    for name in dict.fromkeys(modules):
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser(argv[0] if argv else None).parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except OSError as err:  # a path given on the command line that cannot be read or written
        reason = "no such file or directory" if isinstance(err, FileNotFoundError) else err.strerror or str(err)
        where = f"{err.filename}: " if err.filename else ""
        raise SystemExit(f"visrssi {args.command}: {where}{reason}; check the path") from None


if __name__ == "__main__":
    sys.exit(main())
