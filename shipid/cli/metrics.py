"""``shipid metrics FILE...``: IMO maneuver metrics of record files, as a table or JSON lines."""
from __future__ import annotations

import json
import sys

from shipid.records.io import FORMATS


def register(subparsers) -> None:
    """Add the ``metrics`` subcommand."""
    parser = subparsers.add_parser(
        "metrics",
        help="zigzag and turning-circle metrics (IMO MSC.137(76)) of record files",
        description="Print the maneuver metrics of each FILE (shipid CSV or a SIMMAN 2008 tank "
        "file, detected from its first lines unless --format is given): a table, or with --json "
        "one JSON object per file per line.",
    )
    parser.add_argument("files", nargs="+", metavar="FILE", help="record files")
    parser.add_argument("--format", choices=FORMATS, default=None, help="file format (default: detect)")
    parser.add_argument("--json", action="store_true", help="one JSON object per file per line")
    parser.set_defaults(func=run)


def run(args) -> int:
    """Compute and print the metrics of every file; returns the exit status."""
    from shipid.evaluation.metrics import maneuver_metrics
    from shipid.records.io import read_record

    rows = [maneuver_metrics(read_record(path, format=args.format)) for path in args.files]
    if args.json:
        for row in rows:
            sys.stdout.write(json.dumps(row) + "\n")
    else:
        sys.stdout.write(format_table(rows))
    return 0


def _num(value, digits=2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def format_table(rows) -> str:
    """A fixed-width text table of :func:`~shipid.evaluation.metrics.maneuver_metrics` rows."""
    header = ("file", "maneuver", "overshoots [deg]", "t_init [s]", "advance/L", "transfer/L",
              "tact.D/L", "steady D/L", "T90 [s]", "T180 [s]", "T360 [s]", "IMO")
    lines = []
    for row in rows:
        over = row["overshoots_deg"]
        imo = row["imo"] or {}
        verdict = {True: "pass", False: "FAIL", None: "-"}[imo.get("passed")]
        lines.append((
            row["file"], row["maneuver_name"],
            "-" if not over else " / ".join(f"{v:.1f}" for v in over),
            _num(row["initial_turning_time_s"], 1),
            _num(row["advance_L"]), _num(row["transfer_L"]), _num(row["tactical_diameter_L"]),
            _num(row["steady_diameter_L"]), _num(row["T90_s"], 1), _num(row["T180_s"], 1),
            _num(row["T360_s"], 1), verdict,
        ))
    widths = [max(len(h), *(len(line[k]) for line in lines)) for k, h in enumerate(header)]
    out = ["  ".join(h.ljust(w) for h, w in zip(header, widths))]
    out.append("  ".join("-" * w for w in widths))
    out += ["  ".join(c.ljust(w) for c, w in zip(line, widths)) for line in lines]
    return "\n".join(out) + "\n"
