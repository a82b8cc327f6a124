"""The virtual tank's reference maneuvers: turning and zigzag metrics of the KCS and the KVLCC2.

Simulates the 35 deg turns (both sides) and the 10/10 and 20/20 zigzags (both sides first) of
both ships of the tank, measures them with :mod:`shipid.evaluation.metrics`, checks them against the IMO
MSC.137(76) criteria (at full scale, where the L/V bands apply) and writes a markdown table with
SPEC.md's independent values beside ours. Then the sensor noise: the tank's default
:class:`~shipid.tank.SensorNoise` beside what :func:`~shipid.tank.estimate_noise` finds in the
tank's own noisy records and in the real SIMMAN 2008 HSVA records (when ``../shared/data`` is
there).

Usage::

    python examples/tank_reference.py [OUT.md]      # default reports/tank_reference.md
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from shipid.records.io import read_record
from shipid.records.io.simman import simman2008_dir
from shipid.evaluation.metrics import imo_check
from shipid.evaluation.turning import turning_metrics
from shipid.evaluation.zigzag import zigzag_metrics
from shipid.tank import SHIPS, SensorNoise, estimate_noise, run_maneuver, self_propulsion_n
from shipid.tank.noise import MOTION

#: The real records whose noise is measured (model scale; SIMMAN 2008, see its DATA.md).
HSVA_DIR = simman2008_dir() / "hsva"

#: SPEC.md section 3, an independent implementation (RK4, 0.01 s): turning (advance, transfer,
#: tactical diameter) in L, zigzag (first, second overshoot) in deg.
SPEC = {
    ("kvlcc2", "turning -35"): (3.07, 1.33, 3.12),
    ("kvlcc2", "zigzag -10 -10"): (5.0, 13.6),
    ("kvlcc2", "zigzag -20 -20"): (10.5, 15.7),
    ("kcs", "turning -35"): (3.35, 1.57, 3.58),
    ("kcs", "turning 35"): (3.24, 1.47, 3.35),
    ("kcs", "zigzag -10 -10"): (6.2, 12.4),
    ("kcs", "zigzag 10 10"): (7.9, 9.4),
    ("kcs", "zigzag -20 -20"): (14.0, 16.4),
    ("kcs", "zigzag 20 20"): (16.2, 14.1),
}
MANEUVERS = ("turning -35", "turning 35", "zigzag -10 -10", "zigzag 10 10", "zigzag -20 -20",
             "zigzag 20 20")


def _fmt(value, digits=2):
    return "-" if value is None else f"{value:.{digits}f}"


def _imo(checks) -> str:
    if not checks:
        return "-"
    parts = [f"{c.name} {_fmt(c.value, 2)} <= {_fmt(c.limit, 1)} {'pass' if c.passed else 'FAIL'}"
             for c in checks.values()]
    return "; ".join(parts)


def reference_table() -> str:
    """The markdown report (ships, self-propulsion points, metrics, IMO checks)."""
    lines = ["# Virtual tank reference maneuvers", "",
             "MMG 3-DOF model (Yasukawa & Yoshimura 2015), RK4 at 0.01 s, rate-limited rudder, "
             "constant propeller revolutions at the self-propulsion point; metrics by "
             "`shipid.evaluation.metrics`; IMO MSC.137(76) criteria judged at full scale (Froude). "
             "Maneuver names follow SIMMAN: a negative angle puts the first rudder to starboard. "
             "SPEC: the independent implementation of SPEC.md section 3.", "",
             "| ship | scale | Lpp [m] | U0 [m/s] | Fn | n [1/s] | n full scale [rpm] | L/V full scale [s] |",
             "|---|---|---|---|---|---|---|---|"]
    for key, p in SHIPS.items():
        n = self_propulsion_n(p)
        lv = p.lpp / p.u0 * p.scale**0.5
        lines.append(f"| {p.name} | 1:{p.scale:.3f} | {p.lpp:.4f} | {p.u0:.4f} | {p.froude_number:.4f} "
                     f"| {n:.4f} | {n / p.scale**0.5 * 60:.2f} | {lv:.1f} |")
    lines += ["", "## Turning circles", "",
              "| ship | maneuver | advance/L | transfer/L | tactical D/L | steady D/L | T90 [s] | T180 [s] "
              "| T360 [s] | SPEC adv / tr / TD | IMO (full scale) |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    zig = ["", "## Zigzags", "",
           "| ship | maneuver | overshoots [deg] | initial turning time [s] | SPEC 1st / 2nd | IMO (full scale) |",
           "|---|---|---|---|---|---|"]
    for key in SHIPS:
        for name in MANEUVERS:
            rec = run_maneuver(key, name)
            imo = imo_check(rec.froude_scaled(1.0))
            spec = SPEC.get((key, name))
            digits = 2 if name.startswith("turning") else 1
            spec_text = "-" if spec is None else " / ".join(f"{v:.{digits}f}" for v in spec)
            ship = SHIPS[key].name
            if name.startswith("turning"):
                tm = turning_metrics(rec)
                lines.append(
                    f"| {ship} | {name} | {_fmt(tm.advance_L)} | {_fmt(tm.transfer_L)} | "
                    f"{_fmt(tm.tactical_diameter_L)} | {_fmt(tm.steady_diameter_L)} | {_fmt(tm.T90_s, 1)} | "
                    f"{_fmt(tm.T180_s, 1)} | {_fmt(tm.T360_s, 1)} | {spec_text} | {_imo(imo)} |")
            else:
                zz = zigzag_metrics(rec)
                over = " / ".join(f"{v:.1f}" for v in zz.overshoots_deg)
                zig.append(f"| {ship} | {name} | {over} | {_fmt(zz.initial_turning_time_s, 1)} | "
                           f"{spec_text} | {_imo(imo)} |")
    lines += zig
    lines += ["", "Times are at the tank's scale (model scale); distances in ship lengths.", ""]
    lines += noise_table()
    return "\n".join(lines)


def noise_table(hsva_dir: Path = HSVA_DIR) -> list:
    """Markdown lines: the default sensor noise against what ``estimate_noise`` measures."""
    default = SensorNoise()
    lines = ["## Sensor noise", "",
             "Standard deviation per channel (m/s, rad/s, rad, m): the tank's default `SensorNoise`, "
             "and `estimate_noise` (content above 0.5 Hz, zero-phase 4th-order Butterworth) on the "
             "tank's own noisy KCS -20/-20 (seed 1; below the default because the 0.2 s sensor filter "
             "puts part of the noise under the cutoff) and on the real HSVA records.", "",
             "| source | " + " | ".join(MOTION) + " |", "|---|" + "---|" * len(MOTION),
             "| SensorNoise() default | " + " | ".join(f"{getattr(default, c):.1e}" for c in MOTION) + " |"]
    rows = {"tank KCS -20/-20, default noise": run_maneuver("kcs", "zigzag -20 -20", noise=True, seed=1)}
    for path in sorted(Path(hsva_dir).glob("HSVA_*.dat")):
        rows[path.stem] = read_record(path)
    for name, rec in rows.items():
        est = estimate_noise(rec)
        lines.append(f"| {name} | " + " | ".join(f"{est[c]:.1e}" for c in MOTION) + " |")
    if len(rows) == 1:
        lines += ["", f"(no HSVA records at {hsva_dir}: the real rows are left out)"]
    lines.append("")
    return lines


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else Path("reports") / "tank_reference.md"
    start = time.perf_counter()
    text = reference_table()
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    print(f"wrote {out} in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
