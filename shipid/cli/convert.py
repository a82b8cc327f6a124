"""``shipid convert``: a table of one's own measurements as a shipid record CSV."""
from __future__ import annotations

import json
import sys

from shipid.cli._options import nonnegative_float, positive_float
from shipid.errors import RecordError


def _pairs(text: str | None, what: str) -> dict:
    """``"a=b,c=d"`` as ``{"a": "b", "c": "d"}``."""
    out = {}
    for item in (text or "").split(","):
        if not item.strip():
            continue
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise RecordError(f"--{what} {text!r}: expected channel=value pairs separated by commas, "
                              f"e.g. psi=deg,delta=deg")
        out[key.strip()] = value.strip()
    return out


def register(subparsers) -> None:
    """Add the ``convert`` subcommand."""
    parser = subparsers.add_parser(
        "convert",
        help="read a table of your own measurements (any column names and units) into a shipid record CSV",
        description="Read a delimited table with a header row (trial logs, tank exports, "
        "spreadsheets) into a shipid record CSV, which every shipid command reads. Channels are "
        "found by name (t/time, u/surge, v/sway, r/yaw rate, psi/heading, delta/rudder, x/north, "
        "y/east, xdot/ydot earth-fixed, n/rps/rpm; see shipid.records.io.table), units from the header "
        "('psi[deg]', 'u (kn)') or --units; angles and yaw rates must have a declared unit.",
    )
    parser.add_argument("table", help="the table file")
    parser.add_argument("--ship", required=True, help="ship name (records of one model share it)")
    parser.add_argument("--lpp", required=True, type=positive_float, metavar="M",
                        help="length between perpendiculars at the table's scale, m")
    parser.add_argument("--scale", type=positive_float, default=1.0, help="scale ratio (1 = full scale)")
    parser.add_argument("--rudder-convention", choices=("mmg", "simman"), default="mmg",
                        help="a positive rudder of the table turns to starboard (mmg, the default) or to port (simman)")
    parser.add_argument("--frame", choices=("ned", "enu"), default="ned",
                        help="the table's axes: ned = x north, y east, heading clockwise from north "
                        "(ships); enu = x east, y north, heading counterclockwise from east, v to port (ROS)")
    parser.add_argument("--maneuver", nargs="+", default=["other"], metavar="WORD",
                        help="SIMMAN-style name, e.g. zigzag -20 -20 or turning -35")
    parser.add_argument("--columns", default=None, metavar="CH=NAME,...",
                        help="header names of channels the aliases do not find, e.g. psi=HDG_T,delta=RUD")
    parser.add_argument("--units", default=None, metavar="CH=UNIT,...",
                        help="units over the header's, e.g. psi=deg,delta=deg,r=deg/s,u=kn")
    parser.add_argument("--n", type=nonnegative_float, default=None, metavar="RPS",
                        help="propeller revolutions (1/s) when the table has no n column")
    parser.add_argument("-o", "--output", required=True, metavar="CSV", help="record file to write")
    parser.add_argument("--json", action="store_true", help="print what was read as JSON")
    parser.set_defaults(func=run)


def run(args) -> int:
    """Read the table, write the record, say what was read."""
    from shipid_common.files import check_output
    from shipid.records.io.table import read_table

    check_output(args.output, [args.table])
    record = read_table(args.table, ship=args.ship, lpp=args.lpp, scale=args.scale,
                        rudder_convention=args.rudder_convention, maneuver=" ".join(args.maneuver),
                        columns=_pairs(args.columns, "columns"), units=_pairs(args.units, "units"),
                        n=args.n, frame=args.frame)
    path = record.to_csv(args.output)
    extra = record.meta.extra
    summary = {"record": str(path), "ship": record.meta.ship, "scale": record.meta.scale,
               "samples": len(record), "duration_s": float(record.t[-1] - record.t[0]),
               "frame": extra["frame"], "columns": extra["columns"], "units": extra["units"], "derived": extra["derived"]}
    if args.json:
        sys.stdout.write(json.dumps(summary) + "\n")
    else:
        read = ", ".join(f"{c} <- {name!r} [{extra['units'][c]}]" for c, name in extra["columns"].items())
        derived = "; ".join(f"{c}: {how}" for c, how in extra["derived"].items()) or "none"
        sys.stdout.write(f"{path}: {record.meta.ship} {record.meta.maneuver}, {len(record)} samples over "
                         f"{summary['duration_s']:g} s; read {read}; derived {derived}\n")
    return 0
