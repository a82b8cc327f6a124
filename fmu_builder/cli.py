"""The ``fmu-builder`` command: build and validate shipid FMUs.

::

    fmu-builder build model.json -o KCS.fmu [--backend c|pythonfmu] [--fmi-version 2|3]
    fmu-builder validate KCS.fmu [--model model.json]
"""
from __future__ import annotations

import argparse
import sys

from fmu_builder import BACKENDS


def _build(args) -> int:
    from fmu_builder import build

    path = build(args.model_json, args.output, backend=args.backend, fmi_version=args.fmi_version)
    print(f"wrote {path} ({args.backend} backend, FMI {args.fmi_version}.0)")
    return 0


def _validate(args) -> int:
    try:
        from fmu_builder.validate import validate
    except ImportError as err:
        raise NotImplementedError(f"fmu_builder.validate is not available ({err})") from None
    problems = validate(args.fmu, model_json=args.model)
    for problem in problems:
        print(problem)
    if problems:
        print(f"{args.fmu}: {len(problems)} problem(s)", file=sys.stderr)
        return 1
    print(f"{args.fmu}: valid")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``fmu-builder`` with its subcommands."""
    parser = argparse.ArgumentParser(
        prog="fmu-builder",
        description="Export a shipid model JSON as an FMI co-simulation unit, and check FMUs.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = sub.add_parser("build", help="build an FMU from a model JSON")
    p.add_argument("model_json", help="model file written by shipid (ShipModel.save)")
    p.add_argument("-o", "--output", required=True, help="FMU to write, e.g. KCS.fmu")
    p.add_argument("--backend", choices=BACKENDS, default="c",
                   help="c: native shared library (default); pythonfmu: a PythonFMU FMU")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                   help="FMI version of the co-simulation interface (default 2)")
    p.set_defaults(func=_build)
    p = sub.add_parser("validate", help="validate an FMU (fmpy, fmutool, value references, outputs)")
    p.add_argument("fmu", help="FMU to check")
    p.add_argument("--model", default=None,
                   help="model JSON to compare the outputs against (default: the FMU's resources/model.json)")
    p.set_defaults(func=_validate)
    return parser


def main(argv=None) -> int:
    """Run ``fmu-builder``; returns the exit status (2 with a one-line message on an error)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, RuntimeError, OSError, NotImplementedError) as err:
        print(f"fmu-builder {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
