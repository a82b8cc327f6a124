"""``shipid autopilot KCS.fmu --course-change 20 --tank kcs``: the FMU and the tank ship under one
autopilot (:func:`shipid.autopilot.scenarios.run_comparison`)."""
from __future__ import annotations

import json
import math

from shipid.autopilot.adapter_maneuvers import RUDDER_LIMIT_DEG
from shipid.cli._options import finite_float, positive_float
from shipid.conventions import MAX_RUDDER_RAD
from shipid.errors import ModelError

#: The names of :data:`shipid.autopilot.scenarios.SCENARIOS` (tests/test_cli_startup.py checks
#: they agree), written out so that building the parser imports no numerics.
SCENARIO_NAMES = ("course-change-10", "course-change-20", "course-change-45", "keeping-constant",
                  "keeping-varying", "keeping-noise", "waypoints")

#: Metrics printed in the table (the JSON has all of them).
TABLE = ("overshoot_deg", "settling_time_s", "rms_heading_error_deg", "max_heading_error_deg",
         "rms_rudder_deg", "rudder_travel_deg", "rms_cross_track_m", "max_cross_track_m")


def register(subparsers) -> None:
    """Add the ``autopilot`` subcommand."""
    parser = subparsers.add_parser(
        "autopilot",
        help="steer the identified FMU and the tank ship with the same heading autopilot",
        description="Design a PID heading autopilot (Nomoto fit of a 20/20 zigzag of the FMU, "
        "pole placement) and co-simulate the FMU (fmpy) and the virtual tank's ship under it "
        "over course changes, course keeping and waypoint following; print the metrics of "
        "both. Scenarios: " + ", ".join(SCENARIO_NAMES) + ".",
    )
    parser.add_argument("fmu", metavar="FMU", help="ship FMU (input delta; outputs u v r psi x y)")
    parser.add_argument("--tank", default="kcs", choices=("kcs", "kvlcc2"),
                        help="the virtual tank's ship to compare with (default kcs)")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--course-change", type=finite_float, metavar="DEG",
                       help="one course change of DEG degrees (positive to starboard)")
    which.add_argument("--scenario", metavar="NAME",
                       help="a scenario name, or 'all' for the suite (default course-change-20)")
    parser.add_argument("--step", type=positive_float, default=0.1, metavar="H",
                        help="communication step of the master, s (default 0.1)")
    parser.add_argument("--rudder-limit", type=positive_float, default=RUDDER_LIMIT_DEG, metavar="DEG",
                        help=f"autopilot rudder limit, deg (default {RUDDER_LIMIT_DEG:g})")
    parser.add_argument("--figures", metavar="DIR", default=None, help="write one figure per scenario and the Bode plot of the autopilot loop")
    parser.add_argument("--json", action="store_true",
                        help='print {"fmu": {metrics}, "tank": {metrics}, "gains": {...}} (SI units, deg)')
    parser.set_defaults(func=run)


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run(args) -> int:
    # the scenarios and the folder are judged before python-control and fmpy load (about a
    # second): the suite's names are SCENARIO_NAMES
    if args.course_change is not None:
        names = [f"course-change-{args.course_change:g}"]
    elif args.scenario in (None, ""):
        names = ["course-change-20"]
    elif args.scenario == "all":
        names = list(SCENARIO_NAMES)
    elif args.scenario in SCENARIO_NAMES:
        names = [args.scenario]
    else:  # course-change-N, or an unknown name: get_scenario's ValueError, printed by cli.main
        from shipid.autopilot.scenarios import get_scenario

        names = [get_scenario(args.scenario).name]
    # --step and --rudder-limit are positive and finite (their option types); the design refuses
    # a limit beyond 90 deg too, but only after the FMU's zigzag: refused here before the work
    largest = math.degrees(MAX_RUDDER_RAD)
    if args.rudder_limit > largest:
        raise ModelError(f"--rudder-limit must be in (0, {largest:g}] deg, got {args.rudder_limit!r}")
    if args.figures is not None:  # before the design and the co-simulations
        from shipid_common.files import check_output_folder

        check_output_folder(args.figures, [args.fmu], option="--figures",
                            names=["autopilot_bode.png"] + [f"autopilot_{n}.png" for n in names])
    from shipid.autopilot.scenarios import run_comparison

    out = run_comparison(args.fmu, args.tank, names, step=args.step,
                         rudder_limit_deg=args.rudder_limit, out_dir=args.figures)
    single = len(names) == 1
    fmu = out["fmu"][names[0]] if single else out["fmu"]
    tank = out["tank"][names[0]] if single else out["tank"]
    if args.json:
        doc = {"fmu": fmu, "tank": tank, "gains": out["gains"], "margins": out["margins"],
               "step_s": out["step_s"], "design_source": out["design_source"],
               "scenarios": names, "figures": out["figures"], "bode_figure": out["bode_figure"]}
        print(json.dumps(_jsonable(doc), indent=2))
        return 0
    g = out["gains"]
    print(f"autopilot: Kp {g['Kp']:.4g}, Ki {g['Ki']:.4g} 1/s, Kd {g['Kd']:.4g} s at H = {g['dt']:g} s "
          f"(Nomoto K {g['nomoto']['K']:.4g} 1/s, T {g['nomoto']['T']:.4g} s; "
          f"phase margin {out['margins']['phase_margin_deg']:.1f} deg, "
          f"gain margin {out['margins']['gain_margin_db']:.1f} dB)")
    for name in names:
        print(f"\n{name}            {'FMU':>12} {'tank':>12}")
        for key in TABLE:
            a, b = out["fmu"][name][key], out["tank"][name][key]
            if a is None and b is None:
                continue
            fa = "-" if a is None else f"{a:12.4g}"
            fb = "-" if b is None else f"{b:12.4g}"
            print(f"  {key:<24} {fa:>12} {fb:>12}")
    return 0
