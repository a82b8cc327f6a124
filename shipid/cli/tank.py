"""``shipid tank``: simulate a SIMMAN-named maneuver in the virtual tank and write a record CSV."""
from __future__ import annotations

import sys

from shipid.cli._options import nonnegative_float, nonnegative_int, positive_float
from shipid.records.maneuvers import Maneuver


def register(subparsers) -> None:
    """Add the ``tank`` subcommand."""
    parser = subparsers.add_parser(
        "tank",
        help="simulate a maneuver in the virtual tank (MMG model of the KVLCC2 L7 or the KCS)",
        description="Simulate a maneuver named as SIMMAN names it (a negative angle puts the "
        "first rudder to starboard: 'zigzag -20 -20', 'turning -35'; 'zigzag 20 20' starts to "
        "port) with the MMG model of the ship at model scale (KVLCC2 1:45.714, KCS 1:37.89), at "
        "the self-propulsion revolutions, and write a shipid record CSV (SI units, MMG sign).",
    )
    parser.add_argument("--ship", required=True, choices=("kcs", "kvlcc2"), help="ship of the tank")
    parser.add_argument("--maneuver", required=True, nargs="+", metavar="WORD",
                        help="maneuver name, e.g. zigzag 20 20, zigzag -10/-10, turning -35, straight")
    parser.add_argument("-o", "--output", required=True, metavar="CSV", help="record file to write")
    parser.add_argument("--duration", type=positive_float, default=None, metavar="S",
                        help="simulated time, s (default: enough for the maneuver's metrics)")
    parser.add_argument("--noise", action="store_true", help="add the default seeded sensor noise")
    parser.add_argument("--seed", type=nonnegative_int, default=0, metavar="N", help="noise seed (default 0)")
    parser.add_argument("--dt", type=positive_float, default=0.01, metavar="S", help="integration step, s (default 0.01)")
    parser.add_argument("--output-dt", type=positive_float, default=0.1, metavar="S",
                        help="sampling step of the record, s, a multiple of --dt (default 0.1)")
    parser.add_argument("--pull-out", type=nonnegative_float, default=None, metavar="S",
                        help="turning circle: rudder back to midships this many s after the execute")
    parser.set_defaults(func=run)


def run(args) -> int:
    """Simulate and write the record; prints one line saying what was written."""
    from shipid_common.files import check_output

    check_output(args.output)  # a folder, a missing folder: refused before the simulation
    from shipid.tank import run_maneuver  # scipy: after the check
    # a bad name or setting (run_maneuver checks the steps with check_steps before it simulates)
    # is a ValueError of shipid's, printed by shipid.cli.main
    maneuver = Maneuver.parse(" ".join(args.maneuver))
    record = run_maneuver(args.ship, maneuver, duration_s=args.duration, noise=args.noise,
                          seed=args.seed, dt=args.dt, output_dt=args.output_dt,
                          pull_out_after_s=args.pull_out)
    path = record.to_csv(args.output)
    sys.stdout.write(
        f"{path}: {record.meta.ship} {record.meta.maneuver}, {len(record)} samples over "
        f"{record.t[-1]:g} s, n = {record.meta.extra['n_rps']:.4f} 1/s"
        f"{', noise seed %d' % args.seed if args.noise else ''}\n"
    )
    return 0
