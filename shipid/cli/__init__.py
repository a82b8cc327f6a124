"""The ``shipid`` command: one entry point, each subcommand registered by its own module.

A subcommand module in this package defines ``register(subparsers)``, which adds its parser and
sets ``func`` (called with the parsed arguments; returns the exit status). Modules are found by
name, so adding a subcommand never edits this file.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from shipid.errors import ModelError, RecordError


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand module of this package registered."""
    parser = argparse.ArgumentParser(
        prog="shipid",
        description="Identify sparse ship maneuvering models from free-running records.",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        module.register(subparsers)
    return parser


def main(argv=None) -> int:
    """Run ``shipid``; returns the exit status (2 with a one-line message for bad input)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (RecordError, ModelError, FileNotFoundError) as err:
        print(f"shipid {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
