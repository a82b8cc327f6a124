"""``shipid plot FILE [-o out.png]``: a PNG of a record's time series and trajectory."""
from __future__ import annotations

import sys
from pathlib import Path

from shipid.cli._options import positive_int
from shipid.records.io import FORMATS


def register(subparsers) -> None:
    """Add the ``plot`` subcommand."""
    parser = subparsers.add_parser(
        "plot",
        help="PNG of a record: u, v, r, psi, delta against time and the x-y trajectory",
        description="Plot one record file (any supported format) to a PNG.",
    )
    parser.add_argument("file", metavar="FILE", help="record file")
    parser.add_argument("-o", "--output", default=None, help="PNG to write (default: FILE's name with .png, here)")
    parser.add_argument("--format", choices=FORMATS, default=None, help="file format (default: detect)")
    parser.add_argument("--dpi", type=positive_int, default=100, help="resolution (default 100)")
    parser.set_defaults(func=run)


def run(args) -> int:
    """Read the record and write its figure; prints the PNG's path."""
    from shipid_common.files import check_output

    output = Path(args.output) if args.output else Path(Path(args.file).stem + ".png")
    check_output(args.output or output, [args.file])
    from shipid.evaluation.plotting import save_record_plot  # matplotlib: after the check
    from shipid.records.io import read_record

    record = read_record(args.file, format=args.format)
    save_record_plot(record, output, dpi=args.dpi)
    sys.stdout.write(f"{output}\n")
    return 0
