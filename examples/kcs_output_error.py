"""Output-error refinement of the KCS RVR over noise seeds: what it changes, and how robustly.

For every noise seed the RVM paper's KCS protocol (``examples/kcs_rvm_paper.py``: 465 samples of
the noisy -10/-10 and -20/-20 zigzags, state n with rudder n+1, RK4 0.05 s) is identified with the
settings and spline cutoff of the saved KCS model (``models/kcs_rvr.json``, found by its
hold-out search on seed 0; not re-tuned per seed, :func:`shipid.identification.pipeline.identify_like`), then
refined by output error (:mod:`shipid.identification.refine`) on the same training samples with the saved
model's refinement options (``--channels`` replaces its channels), and then its basis is
re-selected (:func:`shipid.identification.reselect.reselect_and_refine`, ``RESELECTIONS`` rounds of the KCS
example), and averaged with ``AVERAGED_RESELECTIONS`` re-selection (``average=True``: the
project's KCS model). All four are scored on the 20/20 zigzag and the -35 turn of that seed against the
record and the noise-free tank, and the two refined ones on the hold-out -15/-15 zigzag as the
KCS example scores them (its ``HOLDOUT``, on the smoothed record): the column "picked" marks the
one that example would keep. A last table gives each model's
medians over the seeds and the seeds on which it meets every KCS number of issue 4. The hold-out column also gives the output-error misfit of the
whole hold-out zigzag with its start fitted (:func:`shipid.identification.refine.holdout_misfit`, mean square
in noise units on the refinement's channels; about 1 for a model that explains the record to
its noise), shown for comparison and not used to pick.

Usage::

    .venv/bin/python examples/kcs_output_error.py --seeds 0 1 2 3 4 5 6 7 --out reports/kcs_output_error
    .venv/bin/python examples/kcs_output_error.py --seeds 0 1 2 --channels u,v,r,psi   # no track
"""
from __future__ import annotations

import argparse
import importlib.util
import json
from pathlib import Path

from shipid.identification.pipeline import identify_like
from shipid.training.sets import prepare_record
from shipid.model.ship_model import ShipModel
from shipid.identification.refine import holdout_misfit, refine_output_error
from shipid.identification.reselect import refinement_options, reselect_and_refine
from shipid.identification.holdout import holdout_score

ROOT = Path(__file__).resolve().parents[1]


def _paper_example():
    spec = importlib.util.spec_from_file_location("kcs_rvm_paper", ROOT / "examples" / "kcs_rvm_paper.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run_seed(ex, saved: ShipModel, seed: int, channels=None) -> list[dict]:
    """Scores of the unrefined, the refined and the re-selected model of one noise seed
    (refined on ``channels`` instead of the saved model's, if given)."""
    train, holdout, tests, truth = ex.make_data(seed)
    by_name = {rec.meta.maneuver: rec for rec in train}
    model = identify_like(saved, by_name, refine=False)
    options = refinement_options(saved)
    if channels:
        options["channels"] = list(channels)
    refined = refine_output_error(model, train, **options)
    reselected = reselect_and_refine(refined, train, reselections=ex.RESELECTIONS, **options)
    averaged = reselect_and_refine(refined, train, reselections=ex.AVERAGED_RESELECTIONS,
                                   average=True, **options)
    prepared, _ = prepare_record(holdout, cutoff_period=saved.provenance["protocol"]["cutoff_period_s"])
    rows = []
    for label, m in (("RVR", model), ("RVR + output-error", refined),
                     (f"RVR + output-error + re-selected x{ex.RESELECTIONS}", reselected),
                     (f"RVR + output-error averaged with {ex.AVERAGED_RESELECTIONS} re-selection", averaged)):
        res = ex.score_model(m, tests, truth)
        res.pop("preds")
        res.update(seed=seed, label=label, picked="", meets=ex.meets_every_number(res))
        if m is not model:
            res["holdout_m"] = holdout_score(m, prepared, **ex.HOLDOUT)
            # shown, not used to pick: the output-error misfit of the whole hold-out zigzag,
            # its start fitted, in noise units on the refinement's channels
            res["holdout_misfit"] = holdout_misfit(m, holdout, channels=options["channels"],
                                                   cutoff_period=options["cutoff_period"])["misfit"]
        rows.append(res)
    best = min(rows[1:], key=lambda r: r["holdout_m"])
    best["picked"] = "yes"
    return rows


def summary(rows) -> str:
    """Per model: the medians over the seeds of the 20/20 u MSE against the tank and the turn's u
    MSE against the record, and the seeds on which it meets every KCS number of issue 4."""
    import numpy as np

    lines = ["| model | median 20/20 u MSE truth | median -35 turn u MSE meas. | seeds meeting every number |",
             "|---|---|---|---|"]
    groups = {label: [r for r in rows if r["label"] == label] for label in dict.fromkeys(r["label"] for r in rows)}
    groups["picked by the hold-out"] = [r for r in rows if r["picked"]]
    for label, mine in groups.items():
        zz = np.median([r["zigzag_mse_truth"][0] for r in mine])
        turn = np.median([r["turn_mse_measured"][0] if r["turn_mse_measured"] else np.inf for r in mine])
        seeds = [str(r["seed"]) for r in mine if r["meets"]]
        lines.append(f"| {label} | {zz:.3g} | {turn:.3g} | {len(seeds)} of {len(mine)} "
                     f"({', '.join(seeds) or 'none'}) |")
    return "\n".join(lines)


def table(ex, rows) -> str:
    lines = ["| seed | model | vectors (+ monomials) | 20/20 MSE meas. | 20/20 MSE truth | -35 turn MSE meas. "
             "| -35 turn MSE truth | 1st overshoot (tank) | advance | tactical D "
             "| hold-out 4 x 12 s [m] / OE misfit | picked |",
             "|" + "---|" * 12]
    fmt, num, pct, paper = ex.fmt, ex.num, ex.pct, ex.PAPER["rvm"]
    for r in rows:
        holdout = f"{r['holdout_m']:.4g} / {r['holdout_misfit']:.3g}" if "holdout_m" in r else "-"
        lines.append(
            f"| {r['seed']} | {r['label']} | {fmt(r['vectors'], '{:d}')} (+ {fmt(r['monomials'], '{:d}')}) | "
            f"{fmt(r['zigzag_mse_measured'])} | {fmt(r['zigzag_mse_truth'])} | {fmt(r['turn_mse_measured'])} | "
            f"{fmt(r['turn_mse_truth'])} | {num(r['overshoot'])} ({r['overshoot_tank']:.2f}) | "
            f"{pct(r['advance_L'], r['advance_tank_L'])} | {pct(r['tactical_L'], r['tactical_tank_L'])} | "
            f"{holdout} | {r['picked']} |")
    lines.append(f"| - | paper RVM | 3 / 5 / 4 | {fmt(paper['zigzag'])} | - | {fmt(paper['turn'])} | - | - | - | - | - | |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5, 6, 7])
    parser.add_argument("--model", default=str(ROOT / "models" / "kcs_rvr.json"),
                        help="saved model whose settings and refinement options are repeated")
    parser.add_argument("--out", default="reports/kcs_output_error")
    parser.add_argument("--channels", default=None,
                        help="refine on these channels (comma-separated) instead of the saved "
                             "model's, e.g. u,v,r,psi to leave the track out")
    args = parser.parse_args(argv)
    saved = ShipModel.load(args.model)
    if "refinement" not in saved.provenance:
        parser.error(f"{args.model}: no output-error refinement in its provenance")
    ex = _paper_example()
    channels = [c.strip() for c in args.channels.split(",") if c.strip()] if args.channels else None
    rows = [row for seed in args.seeds for row in run_seed(ex, saved, seed, channels)]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = ("# KCS RVR before and after output-error refinement, per noise seed\n\n"
            f"Settings of `{Path(args.model).name}` (not re-tuned per seed), refined on "
            f"{', '.join(channels or refinement_options(saved)['channels'])}. MSE units: u, v (m/s)^2, "
            "r (deg/s)^2; 'meas.' against the noisy record, 'truth' against the noise-free tank.\n\n"
            + table(ex, rows) + "\n\n" + summary(rows) + "\n")
    (out / "README.md").write_text(text, encoding="utf-8")
    (out / "results.json").write_text(json.dumps(rows, indent=1, default=float), encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
