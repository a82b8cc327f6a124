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
from pathlib import Path

from shipid import __version__
from shipid.cli._options import DefaultsHelpFormatter
from shipid.errors import ModelError, RecordError
from shipid_common.files import describe_os_error

_PACKAGE = Path(__file__).resolve().parents[1]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand module of this package registered."""
    parser = argparse.ArgumentParser(
        prog="shipid",
        description="Identify sparse ship maneuvering models from free-running records.",
        formatter_class=DefaultsHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        module.register(subparsers)
    for subparser in subparsers.choices.values():  # every option's help shows its default
        subparser.formatter_class = DefaultsHelpFormatter
    return parser


def main(argv=None) -> int:
    """Run ``shipid``; returns the exit status (2 with a one-line message for bad input or a file
    that cannot be read or written)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (RecordError, ModelError) as err:
        print(f"shipid {args.command}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a missing, unreadable or unwritable file: <file>: <reason>
        print(f"shipid {args.command}: error: {describe_os_error(err)}", file=sys.stderr)
        return 2
    except ValueError as err:
        if not _raised_by_shipid(err):  # a library's ValueError is a bug to see whole
            raise
        print(f"shipid {args.command}: error: {err}", file=sys.stderr)
        return 2


def _raised_by_shipid(err: BaseException) -> bool:
    """True when shipid's own code raised ``err``: its ValueErrors all say what was expected
    (a maneuver name, a hyperparameter list, a time step), so the user gets the one line."""
    tb = err.__traceback__
    while tb.tb_next is not None:
        tb = tb.tb_next
    return Path(tb.tb_frame.f_code.co_filename).resolve().is_relative_to(_PACKAGE)


if __name__ == "__main__":
    sys.exit(main())
