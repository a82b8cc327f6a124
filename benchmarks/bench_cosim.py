"""Autopilot co-simulation speed: real-time factor of a 1000 s course-keeping run (issue 6).

The KCS model (RVR identified from the tank's noisy -10/-10 and -20/-20 zigzags, RK4 at 0.05 s)
as the C FMU and as the pythonfmu FMU, stepped by ``shipid.autopilot.cosim.run_closed_loop`` through fmpy
with the heading autopilot in Python, against a constant yaw-moment disturbance (5 deg of
equivalent rudder), for 1000 s of model-scale ship time at H = 0.1 s (10,000 communication steps);
for reference the same loop with the Python model (``ShipModel.advance``) and the tank's MMG ship
(RK4 at 0.01 s). Real-time factor = simulated time / wall time of the loop (identification, FMU
build and instantiation excluded).

Module interface (see benchmarks/README.md): ``run(ctx) -> list[Section]``; ``job(**kwargs)`` is
what the harness runs in a child process.
"""
from __future__ import annotations

import math
import time

from _harness import Section, fmt_bytes, fmt_seconds

TITLE = "Autopilot co-simulation: real-time factor of a 1000 s course-keeping run"
DURATION = 1000.0
QUICK_DURATION = 100.0
STEP = 0.1
SHIPS = {
    "c": "C FMU (FMI 2) via fmpy",
    "pythonfmu": "pythonfmu FMU (FMI 2) via fmpy",
    "model": "Python model (ShipModel.advance)",
    "tank": "tank MMG ship (RK4 0.01 s)",
}


def _model(tmp):
    import warnings

    from shipid.identification.identify import identify
    from shipid.tank import run_maneuver

    train = [run_maneuver("kcs", "zigzag -10 -10", noise=True, seed=1),
             run_maneuver("kcs", "zigzag -20 -20", noise=True, seed=2)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = identify(train, "rvm", gamma=0.1, every=3, integrator="rk4", dt=0.05)
    return model, model.save(f"{tmp}/kcs.json")


def job(ship: str, duration: float = DURATION, step: float = STEP) -> dict:
    """One timed closed-loop run; returns the loop's wall time and the real-time factor."""
    import tempfile

    from shipid.autopilot.design import HeadingAutopilot, Nomoto, design_pid
    from shipid.autopilot.cosim import FMUShip, ModelShip, TankShip, run_closed_loop
    from shipid.tank import SHIPS as TANK

    kcs = TANK["kcs"]
    with tempfile.TemporaryDirectory() as tmp:
        if ship == "tank":
            adapter = TankShip("kcs")
        else:
            model, path = _model(tmp)
            if ship == "model":
                adapter = ModelShip(model)
            else:
                import fmu_builder

                fmu = fmu_builder.build(path, f"{tmp}/KCS.fmu", backend=ship)
                adapter = FMUShip(fmu)
        design = design_pid(Nomoto(0.33, 4.27), dt=step, rudder_limit=math.radians(20.0),
                            rudder_rate=kcs.rudder_rate)
        adapter.reset(None)  # instantiate and initialise once outside the timed loop
        started = time.perf_counter()
        result = run_closed_loop(adapter, HeadingAutopilot(design), 0.0, duration, step,
                                 state0=(kcs.u0, 0.0, 0.0, 0.0, 0.0, 0.0),
                                 disturbance=math.radians(5.0))
        wall = time.perf_counter() - started
        rms = math.degrees(float((result.heading_error() ** 2).mean() ** 0.5))
        if hasattr(adapter, "close"):
            adapter.close()
    n_steps = result.t.size - 1
    return {"loop_s": wall, "real_time_factor": duration / wall, "steps": n_steps,
            "per_step_us": 1e6 * wall / n_steps, "rms_heading_error_deg": rms}


def run(ctx) -> list[Section]:
    duration = QUICK_DURATION if ctx.quick else DURATION
    repeats = 1 if ctx.quick else 3
    rows = []
    for key, label in SHIPS.items():
        ctx.log(f"  {label}: {duration:g} s at H = {STEP:g} s ...")
        res = ctx.run("bench_cosim.py:job", {"ship": key, "duration": duration, "step": STEP},
                      repeats=repeats)
        if res.ok:
            rows.append([label, str(res.repeats), fmt_seconds(res.get("loop_s")),
                         f"{res.get('real_time_factor'):,.0f}", f"{res.get('per_step_us'):.1f}",
                         f"{res.get('rms_heading_error_deg'):.3f}", fmt_bytes(res.peak_rss)])
            ctx.log(f"      real-time factor {res.get('real_time_factor'):,.0f}")
        else:
            rows.append([label, "-", res.describe(), "-", "-", "-", "-"])
            ctx.log(f"      {res.describe()}: {res.message}")
    text = (f"Course keeping against a constant yaw-moment disturbance (5 deg of equivalent rudder), "
            f"{duration:g} s of KCS model-scale time at H = {STEP:g} s ({round(duration / STEP):,} "
            "communication steps), the autopilot in Python (`shipid.autopilot.cosim.run_closed_loop`). "
            "Real-time factor = simulated time / wall time of the loop; identification, FMU build "
            "and instantiation are outside the timed region.")
    return [Section(TITLE, text=text,
                    headers=["ship", "runs", "loop wall time", "real-time factor", "per step (us)",
                             "RMS heading error (deg)", "peak RSS"],
                    rows=rows,
                    notes=["The RMS heading error is the same run's result: the FMUs and the Python "
                           "model agree to round-off; the tank ship is the truth they are compared with."])]
