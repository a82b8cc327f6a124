"""The identified models and the tank ships under the same heading autopilot (issue 6, item 4).

For each ship, the identified model is built as a C FMU and co-simulated through fmpy with the
heading autopilot (:func:`shipid.autopilot.scenarios.run_comparison`), beside the virtual tank's MMG ship of
the same hull under the very same autopilot, over the scenario suite of :mod:`shipid.autopilot.scenarios`
(course changes of 10, 20 and 45 deg; course keeping against a constant and a slowly varying
yaw-moment disturbance, as an equivalent rudder offset at the plant input, and against sensor
noise; line-of-sight waypoint following). The autopilot of each ship is designed once, from a
Nomoto fit of a 20/20 zigzag of the identified FMU, by pole placement (Fossen's rule).

- **KCS**: the RVR model identified from the KCS virtual tank (``models/kcs_rvm_tuned.json`` of
  ``examples/kcs_rvm_paper.py`` when present, else identified here from the tank's noisy
  -10/-10 and -20/-20 zigzags) against the KCS tank ship: the identified model against its truth.
- **KVLCC2**: the nu-SVR model identified from the real HSVA records (``models/kvlcc2_nu-svr_*.json``
  of ``examples/kvlcc2_nusvr_paper.py`` when present, else identified here from the HSVA 10/5 and
  30/5 zigzags with the paper's settings) against the KVLCC2 tank ship (MMG, Yasukawa & Yoshimura
  2015): two different descriptions of the ship, not a model and its truth. No measured record
  of a closed-loop course change exists in the SIMMAN 2008 data, so there is no measured row.

Also for the KCS: the autopilot exported as a C FMU and the ship + autopilot system run from an
OSP system structure in libcosimpy and from an SSP in ecospy, against the fmpy loop.

Writes to ``--out`` (default ``reports/autopilot``): ``README.md`` (tables), ``results.json``,
one figure per ship and scenario, one bar chart per ship, the Bode plots of the designs, and the
FMUs.

Run::

    .venv/bin/python examples/autopilot_comparison.py [--out reports/autopilot] [--step 0.1]
"""
from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np

from shipid.records.io.simman import simman2008_dir
from shipid.autopilot.scenarios import SCENARIOS, run_comparison

ROOT = Path(__file__).resolve().parent.parent
DATA = simman2008_dir()
METRICS = ("overshoot_deg", "settling_time_s", "rms_heading_error_deg", "max_heading_error_deg",
           "rms_rudder_deg", "rudder_travel_deg", "rms_cross_track_m", "max_cross_track_m")


def kcs_model(path: Path | None):
    from shipid.identification.identify import identify
    from shipid.model.ship_model import ShipModel
    from shipid.tank import run_maneuver

    if path is not None and path.is_file():
        return ShipModel.load(path), str(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path)
    train = [run_maneuver("kcs", "zigzag -10 -10", noise=True, seed=1),
             run_maneuver("kcs", "zigzag -20 -20", noise=True, seed=2)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = identify(train, "rvm", gamma=0.1, every=3, integrator="rk4", dt=0.05)
    return model, "RVR identified here from the tank's noisy -10/-10 and -20/-20 zigzags (gamma 0.1, RK4 0.05 s)"


def kvlcc2_model(path: Path | None, data: Path):
    from shipid.identification.identify import identify
    from shipid.records.io import read_record
    from shipid.model.ship_model import ShipModel

    if path is not None and path.is_file():
        return ShipModel.load(path), str(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path)
    records = [read_record(data / "hsva" / f"HSVA_CPMC_KVLCC2_Z_{n}.dat") for n in ("10_05", "30_05")]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = identify(records, "nu-svr", gamma=(0.176, 0.0312, 0.0442), C=(5.0, 5.0, 4.5), nu=0.5,
                         resample_dt=0.15, integrator="rk4", dt=0.05)
    return model, ("nu-SVR identified here from the HSVA 10/5 and 30/5 zigzags (paper settings, "
                   "resampled at 0.15 s, RK4 0.05 s)")


def _first(*paths):
    for p in paths:
        found = sorted(ROOT.glob(p))
        if found:
            return found[0]
    return None


def _fmt(value, spec="{:.3g}"):
    return "-" if value is None else spec.format(value)


def _diff(a, b):
    if a is None or b is None or b == 0:
        return "-"
    return f"{100 * (a / b - 1):+.1f} %"


def table(result) -> list[str]:
    lines = ["| scenario | metric | identified FMU | tank ship | difference |", "|---|---|---|---|---|"]
    for name in result["fmu"]:
        for key in METRICS:
            a, b = result["fmu"][name][key], result["tank"][name][key]
            if a is None and b is None:
                continue
            lines.append(f"| {name} | {key} | {_fmt(a)} | {_fmt(b)} | {_diff(a, b)} |")
    return lines


def bar_chart(result, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [k for k in METRICS[:6]]
    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    names = list(result["fmu"])
    x = np.arange(len(names))
    for ax, key in zip(axes.flat, keys):
        a = [result["fmu"][n][key] or 0.0 for n in names]
        b = [result["tank"][n][key] or 0.0 for n in names]
        ax.bar(x - 0.2, a, 0.4, label="identified FMU")
        ax.bar(x + 0.2, b, 0.4, label="tank ship")
        ax.set_xticks(x, names, rotation=45, ha="right", fontsize=7)
        ax.set_title(key, fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def system_check(fmu, design, out: Path) -> dict:
    """The KCS FMU + autopilot FMU from OSP (libcosimpy) and SSP (ecospy) vs the fmpy loop."""
    from fmu_builder.autopilot_fmu import build_autopilot
    from fmu_builder.autopilot_system import run_ecos, run_libcosim, write_osp, write_ssp
    from shipid.autopilot.design import HeadingAutopilot, design_pid
    from shipid.autopilot.cosim import FMUShip, run_closed_loop
    from shipid.tank import SHIPS

    kcs = SHIPS["kcs"]
    H, n = 0.25, 400
    d = design_pid(design.nomoto, dt=H, rudder_limit=design.rudder_limit, rudder_rate=design.rudder_rate)
    pilot = build_autopilot(out / "Autopilot.fmu", d.gains())
    s0 = (kcs.u0, 0.0, 0.0, 0.0, 0.0, 0.0)
    ref = run_closed_loop(FMUShip(fmu), HeadingAutopilot(d), math.radians(20), n * H, H, state0=s0, delay=1)
    scale = np.max(np.abs(ref.state), axis=0)
    res = {"step_s": H, "steps": n}
    try:
        got = run_libcosim(write_osp(out / "osp", fmu, pilot, H, psi_ref=math.radians(20), state0=s0), n)
        res["libcosim_max_rel_diff"] = float(np.max(np.abs(got["state"] - ref.state[1:]) / scale))
    except Exception as err:  # noqa: BLE001 - reported in the README, the example goes on
        res["libcosim_error"] = repr(err)
    try:
        got = run_ecos(write_ssp(out / "ship_autopilot.ssp", fmu, pilot, psi_ref=math.radians(20), state0=s0), H, n)
        res["ecos_max_rel_diff"] = float(np.max(np.abs(got["state"] - ref.state) / scale))
    except Exception as err:  # noqa: BLE001
        res["ecos_error"] = repr(err)
    return res


def main(argv=None) -> int:
    import fmu_builder

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="reports/autopilot")
    parser.add_argument("--step", type=float, default=0.1, help="communication step, s")
    parser.add_argument("--kcs-model", type=Path, default=None)
    parser.add_argument("--kvlcc2-model", type=Path, default=None)
    parser.add_argument("--data", type=Path, default=DATA)
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.time()

    ships = {}
    kcs_path = args.kcs_model or _first("models/kcs_rvm_tuned.json", "models/kcs_rvm_paper.json")
    ships["kcs"] = kcs_model(kcs_path)
    if (args.data / "hsva").is_dir():
        kv_path = args.kvlcc2_model or _first("models/kvlcc2_nu-svr*.json", "models/kvlcc2_*.json")
        ships["kvlcc2"] = kvlcc2_model(kv_path, args.data)

    results, lines = {}, ["# Autopilot co-simulation: identified FMU vs tank ship", ""]
    lines += [f"Communication step H = {args.step:g} s; settling band max(5 % of the change, 0.5 deg); "
              "the disturbance is an equivalent rudder offset added at the plant input. "
              "Autopilot designed once per ship from a Nomoto fit of a 20/20 zigzag of the identified "
              "FMU (pole placement at (s^2 + 2 zeta wn s + wn^2)(s + wn/10), zeta 0.9), rudder limit "
              "20 deg, the tank ship's rudder rate.", ""]
    for tank, (model, source) in ships.items():
        fmu = fmu_builder.build(model.save(out / f"{tank}_model.json"), out / f"{tank.upper()}.fmu")
        res = run_comparison(fmu, tank, args.scenarios, step=args.step, out_dir=out / tank)
        g, m = res["gains"], res["margins"]
        from shipid.autopilot.design import AutopilotDesign, Nomoto

        design = AutopilotDesign(**{**{k: g[k] for k in g if k != "nomoto"}, "nomoto": Nomoto(**g["nomoto"])})
        design.bode_plot(out / f"{tank}_bode.png")
        bar_chart(res, out / f"{tank}_metrics.png", f"{tank.upper()}: identified FMU vs tank ship")
        lines += [f"## {tank.upper()}", "", f"Identified model: {source}.", "",
                  f"Nomoto K = {g['nomoto']['K']:.4g} 1/s, T = {g['nomoto']['T']:.4g} s; Kp = {g['Kp']:.4g}, "
                  f"Ki = {g['Ki']:.4g} 1/s, Kd = {g['Kd']:.4g} s, wn = {g['wn']:.4g} rad/s; phase margin "
                  f"{m['phase_margin_deg']:.1f} deg, gain margin {m['gain_margin_db']:.1f} dB.", ""]
        lines += table(res) + [""]
        lines += [f"Figures: `{tank}/autopilot_<scenario>.png`, `{tank}_metrics.png`, `{tank}_bode.png`.", ""]
        if tank == "kcs":
            check = system_check(fmu, design, out)
            res["system_check"] = check
            lines += ["### Ship + autopilot FMUs in libcosimpy (OSP) and ecospy (SSP)", "",
                      f"20 deg course change, H = {check['step_s']} s, {check['steps']} steps; largest "
                      "difference from the fmpy loop (delay 1, as a Jacobi master), relative to each "
                      f"state's range: libcosim {_fmt(check.get('libcosim_max_rel_diff'), '{:.2g}')}"
                      f"{' (' + check['libcosim_error'] + ')' if 'libcosim_error' in check else ''}, "
                      f"ecos {_fmt(check.get('ecos_max_rel_diff'), '{:.2g}')}"
                      f"{' (' + check['ecos_error'] + ')' if 'ecos_error' in check else ''}.", ""]
        res.pop("runs")
        res["model_source"] = source
        results[tank] = res
    lines += [f"Run time {time.time() - started:.0f} s."]
    (out / "README.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    (out / "results.json").write_text(json.dumps(results, indent=2, default=float), encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
