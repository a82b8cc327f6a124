"""``shipid fmu-maneuver``: closed-loop maneuvers by stepping an exported FMU with fmpy.

::

    shipid fmu-maneuver KCS.fmu --zigzag 20 20 [-o zz.csv]
    shipid fmu-maneuver KCS.fmu --turn -35 [--duration 600] [--json]

The angles are SIMMAN names (``--turn -35`` and ``--zigzag -20 -20`` put the first rudder to
starboard). The rudder program of :mod:`shipid.rudder` reads the FMU's outputs after every
communication step, its order goes through the rate-limited steering gear, and the rudder is
held over each step exactly as ``ShipModel.simulate`` does; so the FMU's maneuver equals the
Python model's, overshoots included. The library call is :func:`fmu_maneuver`.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from shipid.cli._options import check_steps, finite_float, positive_float

STATES = ("u", "v", "r", "psi", "x", "y")


def fmu_maneuver(fmu_path, maneuver, duration: float | None = None, *, dt: float | None = None,
                 rudder_rate: float | None = None, rudder_limit: float | None = None,
                 state0: dict | None = None, delta0: float = 0.0):
    """Run a closed-loop maneuver with an FMU (FMI 2 or 3 co-simulation) through fmpy.

    Parameters
    ----------
    fmu_path : str or Path
        A shipid FMU (input ``delta``, outputs ``u v r psi x y``).
    maneuver : str, Maneuver or rudder program
        ``"zigzag 20 20"``, ``"turning -35"`` (SIMMAN sign), or an object with
        ``reset(t0, state)`` and ``command(t, state)``.
    duration : float, optional
        Simulated time, s (default 25 L / u0 from the FMU's model JSON).
    dt : float, optional
        Communication step, s (default: the FMU's DefaultExperiment step).
    rudder_rate, rudder_limit : float, optional
        Steering gear, rad/s and rad (default: the training records', from the FMU's model JSON;
        the limit is at least 35 deg).
    state0 : dict, optional
        Initial state parameters ``u0 ... y0`` set before initialization.
    delta0 : float
        Rudder angle at the start, rad.

    Returns
    -------
    Record
        The maneuver in the MMG convention at the model's scale.
    """
    import numpy as np

    from shipid.autopilot.cosim import FMUShip
    from shipid.errors import ModelError
    from shipid.model.ship_model import _check_rudder_angle, _program, _rate_limit, steering_gear
    from shipid.records.record import Record, RecordMeta

    fmu_path = Path(fmu_path)
    if not fmu_path.is_file():
        raise FileNotFoundError(f"{fmu_path}: no such FMU")
    try:
        ship = FMUShip(fmu_path, instance_name="fmu_maneuver")
    except ValueError as err:
        raise ModelError(f"{fmu_path}: {err}") from None
    try:
        md = ship.md
        info = ship.model_info
        provenance = info.get("provenance") or {}
        program, name = _program(maneuver)
        lpp = float(info.get("lpp_m", 1.0))
        s0 = ship.default_state()
        names = [n + "0" for n in STATES]
        for key, value in (state0 or {}).items():
            if key not in names:
                raise ModelError(f"state0: unknown parameter {key!r}; expected {', '.join(names)}")
            s0[names.index(key)] = float(value)
        if duration is None:
            duration = 25.0 * lpp / max(abs(s0[0]), 1e-6)
        if not duration > 0:
            raise ModelError(f"duration: expected a positive time in s, got {duration!r}")
        step = float(dt if dt is not None else (md.defaultExperiment.stepSize or 0.1))
        check_steps(duration, step)
        try:
            rate, limit = steering_gear(provenance, rudder_rate, rudder_limit)
        except ModelError as err:
            raise ModelError(f"{err} (shipid fmu-maneuver --rudder-rate, in deg/s)") from None
        _check_rudder_angle(name, limit)
        next_rudder = str(provenance.get("pairing", "same")) == "next"

        n = max(1, int(round(duration / step)))
        t = step * np.arange(n + 1)
        states = np.empty((t.size, 6))
        deltas = np.empty(t.size)
        states[0] = ship.reset(s0)
        deltas[0] = float(delta0)
        program.reset(0.0, states[0].copy())
        for k in range(n):
            h = t[k + 1] - t[k]
            cmd = float(np.clip(program.command(float(t[k]), states[k].copy()), -limit, limit))
            deltas[k + 1] = _rate_limit(deltas[k], cmd, rate * h)
            held = deltas[k + 1] if next_rudder else deltas[k]
            states[k + 1] = ship.step(t[k], held, h)
    finally:
        ship.close()
    meta = RecordMeta(ship=str(info.get("ship", md.modelName)), lpp=lpp,
                      scale=float(info.get("scale", 1.0)), source=f"FMU {fmu_path.name} (fmpy)",
                      maneuver=name, rudder_convention="mmg")
    return Record(t=t, u=states[:, 0], v=states[:, 1], r=states[:, 2], psi=states[:, 3],
                  x=states[:, 4], y=states[:, 5], delta=deltas, n=np.zeros(t.size), meta=meta,
                  name=f"FMU: {name}")


def register(subparsers):
    p = subparsers.add_parser(
        "fmu-maneuver", help="closed-loop zigzag or turning maneuver with an exported FMU",
        description="Step a shipid FMU with fmpy under a closed-loop rudder program. Angles are "
                    "SIMMAN names: '--turn -35' and '--zigzag -20 -20' put the first rudder to "
                    "starboard.")
    p.add_argument("fmu", help="FMU built by fmu-builder (FMI 2 or 3)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--zigzag", nargs=2, type=finite_float, metavar=("DELTA", "PSI"),
                     help="zigzag rudder and switching heading, deg (e.g. 20 20)")
    src.add_argument("--turn", type=finite_float, metavar="DELTA", help="turning circle rudder, deg (e.g. -35)")
    p.add_argument("--duration", type=positive_float, default=None, help="simulated time, s (default 25 L/U0)")
    p.add_argument("--dt", type=positive_float, default=None,
                   help="communication step, s (default: the FMU's; at most the duration)")
    p.add_argument("--rudder-rate", type=positive_float, default=None,
                   help="rudder rate, deg/s (default: the model's training records')")
    p.add_argument("-o", "--output", default=None, help="record CSV to write")
    p.add_argument("--json", action="store_true", help="print the maneuver metrics as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from shipid_common.files import check_output
    from shipid.evaluation.metrics import maneuver_metrics

    if args.output:
        check_output(args.output, [args.fmu])
    if args.zigzag is not None:
        name = f"zigzag {args.zigzag[0]:g} {args.zigzag[1]:g}"
    else:
        name = f"turning {args.turn:g}"
    from shipid.rudder import program_from_maneuver

    program_from_maneuver(name)  # angles beyond any rudder refused, in degrees, before the FMU loads
    if args.duration is not None and args.dt is not None:
        check_steps(args.duration, args.dt)
    rate = None if args.rudder_rate is None else math.radians(args.rudder_rate)
    record = fmu_maneuver(args.fmu, name, args.duration, dt=args.dt, rudder_rate=rate)
    if args.output:
        record.to_csv(args.output)
    metrics = maneuver_metrics(record)
    if args.json:
        print(json.dumps(metrics))
    else:
        keys = ("overshoots_deg", "advance_L", "transfer_L", "tactical_diameter_L", "steady_diameter_L")
        shown = ", ".join(f"{k} {metrics[k]}" for k in keys if metrics.get(k) is not None)
        print(f"{record.meta.maneuver}: {len(record)} samples, {record.t[-1] - record.t[0]:g} s; {shown}")
    return 0
