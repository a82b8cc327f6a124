"""``shipid simulate``: a model JSON driven by a maneuver program or a record's rudder."""
from __future__ import annotations

import math
import warnings
from pathlib import Path

from shipid.cli._options import open_fraction, positive_float
from shipid.cli._summary import print_maneuver
from shipid.conventions import STATE, check_steps


def register(subparsers):
    p = subparsers.add_parser(
        "simulate", help="simulate a maneuver with an identified model",
        description="Closed-loop zigzag/turning maneuvers (SIMMAN names: 'zigzag -20 -20' and "
                    "'turning -35' put the first rudder to starboard) or a replay of a record's "
                    "rudder, written as a shipid record CSV.")
    p.add_argument("model", help="model JSON")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--maneuver", nargs="+", metavar="WORD",
                     help="e.g. --maneuver zigzag 20 20, --maneuver turning -35")
    src.add_argument("--rudder-from", metavar="RECORD", help="replay the rudder of a record")
    p.add_argument("--format", default=None, help="format of --rudder-from (default: detect)")
    p.add_argument("--duration", type=positive_float, default=None,
                   help="simulated time, s (default: 25 L/U0 for programs, the record's for replays)")
    p.add_argument("--dt", type=positive_float, default=None,
                   help="output step, s (default: the model's; at most the duration)")
    p.add_argument("--rudder-rate", type=positive_float, default=None, help="rudder rate, deg/s (default: the model's)")
    p.add_argument("--band", action="store_true", help="also write the RVR uncertainty band (CSV)")
    p.add_argument("--level", type=open_fraction, default=0.95, help="probability of the band")
    p.add_argument("-o", "--output", default=None, help="record CSV to write")
    p.add_argument("--plot", default=None, help="PNG of the simulated maneuver")
    p.add_argument("--json", action="store_true", help="print the metrics of the prediction as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    import sys

    import numpy as np

    from shipid.errors import ExtrapolationWarning, ModelError
    from shipid_common.files import atomic_write, check_output
    from shipid.model.ship_model import ShipModel

    if args.rudder_from and (args.dt is not None or args.rudder_rate is not None):  # ignored before
        raise ModelError("--dt and --rudder-rate are of a closed-loop --maneuver; a replay of "
                         "--rudder-from steps on the record's times with the record's rudder")
    inputs = [args.model, args.rudder_from]
    band_path = None
    if args.output:
        check_output(args.output, inputs)
        if args.band:
            band_path = Path(args.output).with_name(Path(args.output).stem + "_band.csv")
            check_output(band_path, inputs, option="--band", outputs={"-o": args.output})
    if args.plot:
        check_output(args.plot, inputs, option="--plot", outputs={"-o": args.output, "--band": band_path})
    model = ShipModel.load(args.model)
    rate = None if args.rudder_rate is None else math.radians(args.rudder_rate)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ExtrapolationWarning)
        if args.rudder_from:
            from shipid.records.io import read_record

            rudder = read_record(args.rudder_from, format=args.format)
            out = model.simulate(rudder, args.duration, uncertainty=args.band, level=args.level)
        else:
            name = " ".join(args.maneuver)
            u0 = model.initial_state.get("u0") or 1.0
            duration = args.duration or 25.0 * model.lpp / max(abs(u0), 1e-6)
            check_steps(duration, model.dt if args.dt is None else args.dt, unit_step=model.dt)
            out = model.simulate(name, duration, dt=args.dt, rudder_rate=rate,
                                 uncertainty=args.band, level=args.level)
    for w in caught:
        print(f"shipid simulate: warning: {w.message}", file=sys.stderr)
    record, band = out if args.band else (out, None)
    if args.output:
        record.to_csv(args.output)
        if band is not None:
            header = "t[s]," + ",".join(f"{n}_low,{n}_high" for n in STATE)
            cols = [band.t] + [c for j in range(len(STATE)) for c in (band.lower[:, j], band.upper[:, j])]
            with atomic_write(band_path, option="--band") as fh:
                np.savetxt(fh, np.column_stack(cols), delimiter=",", header=header, comments="")
    if args.plot:
        from shipid.evaluation.evaluate import plot_comparison

        plot_comparison(record, record, band, path=args.plot, title=f"{model.ship}: {record.meta.maneuver} (model)")
    print_maneuver(record, args.json)
    return 0
