"""The main job of ``make demo``: the whole chain on the built-in default, the KCS.

Stages, each a section of one markdown report with its figures in the output folder:

1. **Tank records**: the KCS maneuvers of the RVM paper (-10/-10 and -20/-20 zigzags for
   training, the 20/20 zigzag and the -35 deg turn for testing) from the virtual tank with
   sensor noise, written as shipid CSV files, with their IMO metrics.

Later stages (identification, FMU export, autopilot co-simulation) append their own sections.
"""
from __future__ import annotations

import logging
import time
from pathlib import Path

from shipid.metrics import maneuver_metrics
from shipid.plotting import save_record_plot

log = logging.getLogger(__name__)

#: The RVM paper's KCS maneuvers (SIMMAN names: negative = first rudder to starboard).
KCS_MANEUVERS = ("zigzag -10 -10", "zigzag -20 -20", "zigzag 20 20", "turning -35")
SEED = 2023


def _fmt(value, digits=3):
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def tank_records(out: Path, *, noise: bool = True) -> tuple[dict, list[str]]:
    """Stage 1: simulate the KCS maneuvers, save them, and tabulate their metrics."""
    from shipid.tank import run_maneuver

    records, rows = {}, []
    for k, name in enumerate(KCS_MANEUVERS):
        rec = run_maneuver("kcs", name, noise=noise, seed=SEED + k)
        slug = name.replace(" ", "_")
        rec.to_csv(out / f"kcs_{slug}.csv")
        save_record_plot(rec, out / f"kcs_{slug}.png")
        records[name] = rec
        m = maneuver_metrics(rec)
        rows.append((name, m, m["imo"]["passed"]))
    lines = [
        "## 1. Tank records: KCS (SIMMAN 2020 model, 1:37.89) from the MMG virtual tank",
        "",
        f"Sensor noise seeded from {SEED}. Overshoots in deg, distances in L, times in s (model scale).",
        "",
        "| maneuver | overshoots | advance | transfer | tactical D | steady D | T90 | T180 | IMO |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, m, passed in rows:
        over = " / ".join(f"{o:.1f}" for o in (m.get("overshoots_deg") or [])[:3]) or "-"
        lines.append(
            f"| {name} | {over} | {_fmt(m.get('advance_L'))} | {_fmt(m.get('transfer_L'))} | "
            f"{_fmt(m.get('tactical_diameter_L'))} | {_fmt(m.get('steady_diameter_L'))} | "
            f"{_fmt(m.get('T90_s'))} | {_fmt(m.get('T180_s'))} | "
            f"{'pass' if passed else ('fail' if passed is not None else '-')} |"
        )
    lines += [""] + [f"![{n}](kcs_{n.replace(' ', '_')}.png)" for n in KCS_MANEUVERS] + [""]
    return records, lines


def run_demo(out: str | Path = "reports/demo", *, noise: bool = True) -> Path:
    """Run every stage and write ``report.md`` in ``out``; returns the report's path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    lines = ["# shipid demo: KCS from tank records to an FMU under an autopilot", ""]
    _records, section = tank_records(out, noise=noise)
    lines += section
    lines += [f"_Demo ran in {time.perf_counter() - start:.1f} s._", ""]
    report = out / "report.md"
    report.write_text("\n".join(lines), encoding="utf-8")
    return report
