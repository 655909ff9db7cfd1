"""The `visrssi` command: one sub-command per tool, each registered by its own module."""

from __future__ import annotations

import argparse
import importlib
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
    parser = argparse.ArgumentParser(prog="visrssi", description=__doc__)
    subparsers = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
