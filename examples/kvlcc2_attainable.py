"""How close can a model of this class come to the nu-SVR paper's Table 2 on the HSVA records?

``examples/kvlcc2_nusvr_paper.py`` repeats the paper's protocol (train on the HSVA 10/5 and 30/5,
hold out the 20/5) and misses its Table 2 speed RMSE on the 10/10 S, 15/5 and 20/10 S zigzags
(issue 4). This script asks whether any model of the class ``(u', v', r') = f(u, v, r, delta)``,
replayed as that example replays (the measured rudder from the measured first state, Euler,
RMSE at full scale against the raw records), reaches those rows when it is allowed to see
more than the protocol does. Each row below sees more:

1. ``protocol``: the committed models of the paper's protocol (``models/kvlcc2_*.json``).
2. ``one-step, all six``: one-step fit on all six HSVA zigzags, the validation ones included
   (nu-SVR with the paper's settings; the polynomial + RBF RVR with the protocol's tuned settings).
3. ``+ output error, all six``: row 2's RVR refined by output error on all six records.
4. ``fit + output error, the three``: fitted and refined on the three Table 2 records only,
   the 10/10 S (67 s, a third of the others) weighted by each of ``--weights`` (every sample
   of it against every n-th of the others), so that it counts; and once more with a richer
   basis (:data:`RICH`: RBF gamma 0.2, monomials to degree 4).
5. ``in-sample``: fitted and refined on one record, replayed on that same record.

A refinement starts from the one-step fit on its records; where that fit's own replay of one of
them diverges, from the protocol's polynomial + RBF RVR instead (the row is marked ``+``).
The refinements hold every record's start at its measured first state (``fit_start=False``,
as the replays start), fit u, v, r, each record's channels scaled by the unrefined model's
misfit (``noise_sd="misfit"``), with no equation-error prior (``prior=0``: a best fit, not a
regularised one).

Writes ``--out`` (default ``reports/kvlcc2_attainable``): ``README.md`` (the table) and
``results.json``. About 14 min on 2 cores (the richer basis's fit and refinement is most of it).

Run (the pinned BLAS kernels of the README's "Reproducible numerics")::

    make kvlcc2-attainable
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import sys
import time
import warnings
from pathlib import Path

from joblib import Parallel, delayed
from sklearn.exceptions import ConvergenceWarning

sys.path.insert(0, str(Path(__file__).resolve().parent))
import kvlcc2_nusvr_paper as protocol  # noqa: E402  (the protocol's records, settings, scoring)

from shipid.errors import DivergenceError  # noqa: E402
from shipid.identify import hyperparameters, training_set  # noqa: E402
from shipid.model import ShipModel  # noqa: E402
from shipid.refine import refine_output_error  # noqa: E402

ROOT = protocol.ROOT
HSVA = [k for k in protocol.RECORDS if k.startswith("HSVA")]
TABLE2_ROWS = ("HSVA 10/10 S", "HSVA 15/5", "HSVA 20/10 S")
#: The protocol's tuned polynomial + RBF RVR: its settings are refitted on more data.
POLY_RBF_MODEL = ROOT / "models" / "kvlcc2_rvr_poly_rbf.json"
#: Committed models of the protocol, by row name.
PROTOCOL_MODELS = {
    "nu-SVR, published settings": "kvlcc2_nusvr_paper.json",
    "RVR, dynamic simulation (the experiment's tuned model)": "kvlcc2_rvr_ds.json",
    "RVR poly+RBF, dynamic simulation": "kvlcc2_rvr_poly_rbf.json",
    "RVR poly+RBF, dynamic simulation + output-error": "kvlcc2_rvr_poly_rbf_oe.json",
}
CHANNELS = ("u", "v", "r")
#: A richer basis for the three-record fit: wider RBF columns (gamma 0.2 against the tuned
#: 0.05/0.05/0.02, so more of them are kept) and monomials up to degree 4 (69 candidates against 34).
RICH = {k: {"gamma": 0.2, "noise_variance": None, "u_scale": 1.0, "polynomial_degree": 4} for k in "uvr"}
RICH_WEIGHT = 8
EVERY = 3
MAX_NFEV = 60


def rmse_rows(model: ShipModel, records: dict, keys) -> dict:
    """Full-scale RMSE of u, v, r (m/s, deg/s) of a replay of each record; "diverged" if it does."""
    out = {}
    for key in keys:
        result = protocol.validate(model, {key: records[key]})[key]
        out[key] = result.get("rmse_full_scale", "diverged")
    return out


def fit_rvr(records: list, settings: dict) -> ShipModel:
    ts = training_set(records, resample_dt=protocol.PAPER_STEP_S)
    return protocol.fit(ts, "rvm", settings, {}, rvr_options=protocol.poly_rvr_options(ts))


def refined(model: ShipModel, records: list, every) -> ShipModel:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return refine_output_error(model, records, every=every, channels=CHANNELS, noise_sd="misfit",
                                   fit_start=False, prior=0.0, max_nfev=MAX_NFEV)


def refinement_task(name: str, fit_keys, refine_keys, every, score_keys, settings: dict,
                    data_dir: Path) -> dict:
    """One row: fit on ``fit_keys``, refine on ``refine_keys``, score on ``score_keys`` (a worker)."""
    start = time.perf_counter()
    records = protocol.load_records(data_dir)
    targets = [records[k] for k in refine_keys]
    try:
        model, began = refined(fit_rvr([records[k] for k in fit_keys], settings), targets, every), "fit"
    except DivergenceError:
        # the fit's own replay diverges: refine the protocol's model instead (it replays them all)
        model, began = refined(ShipModel.load(POLY_RBF_MODEL), targets, every), "protocol model"
    return {"name": name, "fitted_on": list(fit_keys), "refined_on": list(refine_keys),
            "every": every, "refinement_start": began, "rmse": rmse_rows(model, records, score_keys),
            "elapsed_s": time.perf_counter() - start}


def run(out: Path, *, data_dir: Path, weights, n_jobs: int) -> dict:
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    records = protocol.load_records(data_dir)
    settings = ShipModel.load(POLY_RBF_MODEL).provenance["hyperparameters"]
    rows = []
    for name, file in PROTOCOL_MODELS.items():
        rows.append({"name": f"protocol: {name}", "fitted_on": list(protocol.TRAIN),
                     "rmse": rmse_rows(ShipModel.load(ROOT / "models" / file), records, TABLE2_ROWS)})
    ts_all = training_set([records[k] for k in HSVA], resample_dt=protocol.PAPER_STEP_S)
    nu = protocol.fit(ts_all, "nu-svr", hyperparameters("nu-svr", **protocol.PAPER_SETTINGS), {})
    rows.append({"name": "one-step, all six: nu-SVR, published settings", "fitted_on": HSVA,
                 "rmse": rmse_rows(nu, records, TABLE2_ROWS)})
    rvr = protocol.fit(ts_all, "rvm", settings, {}, rvr_options=protocol.poly_rvr_options(ts_all))
    rows.append({"name": "one-step, all six: RVR poly+RBF", "fitted_on": HSVA,
                 "rmse": rmse_rows(rvr, records, TABLE2_ROWS)})
    def every_of(w):
        return tuple(1 if k == "HSVA 10/10 S" else w for k in TABLE2_ROWS)

    tasks = [("+ output error, all six: RVR poly+RBF", HSVA, HSVA, EVERY, TABLE2_ROWS, settings)]
    tasks += [(f"fit + output error, the three (10/10 S x{w}): RVR poly+RBF", TABLE2_ROWS, TABLE2_ROWS,
               every_of(w), TABLE2_ROWS, settings) for w in weights]
    tasks += [(f"fit + output error, the three (10/10 S x{RICH_WEIGHT}): RVR poly+RBF, richer basis "
               f"(gamma {RICH['u']['gamma']:g}, degree {RICH['u']['polynomial_degree']})", TABLE2_ROWS,
               TABLE2_ROWS, every_of(RICH_WEIGHT), TABLE2_ROWS, RICH)]
    tasks += [(f"in-sample: RVR poly+RBF fitted and refined on {k} alone", (k,), (k,), EVERY, (k,), settings)
              for k in TABLE2_ROWS]
    # the longest task (the richer basis, about 14 min) first, so that two workers share the rest
    tasks.sort(key=lambda task: task[5] is not RICH)
    rows += Parallel(n_jobs=n_jobs)(delayed(refinement_task)(*task, data_dir) for task in tasks)
    results = {"created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
               "settings": settings, "channels": CHANNELS, "max_nfev": MAX_NFEV, "weights": list(weights),
               "paper_table2": {k: protocol.PAPER_TABLE2[k] for k in TABLE2_ROWS}, "rows": rows,
               "elapsed_s": time.perf_counter() - started}
    (out / "results.json").write_text(json.dumps(protocol._jsonable(results), indent=1), encoding="utf-8")
    (out / "README.md").write_text(report(results), encoding="utf-8")
    return results


def _cell(rmse, key) -> str:
    value = rmse.get(key)
    if value is None:
        return ""
    if value == "diverged":
        return "diverged"
    paper = protocol.PAPER_TABLE2[key]
    marks = ["" if value[c] <= p else "*" for c, p in zip(("u", "v", "r"), paper)]
    return " / ".join(f"{value[c]:.4f}{m}" for c, m in zip(("u", "v", "r"), marks))


def report(results) -> str:
    head = "| fit | " + " | ".join(TABLE2_ROWS) + " |"
    lines = [
        "# KVLCC2: how close a model of the class comes to the paper's Table 2",
        "",
        f"Generated by `examples/kvlcc2_attainable.py` on {results['created']} "
        f"({results['elapsed_s']:.0f} s). RMSE of u / v (m/s) / r (deg/s) at full scale of a replay of "
        "the measured rudder from the measured first state (as `examples/kvlcc2_nusvr_paper.py`). "
        "`*`: above the paper's Table 2; `+`: refined from the protocol's model, the one-step fit "
        "diverging in its own replay. RVR poly+RBF settings: the protocol's tuned ones "
        f"(`{POLY_RBF_MODEL.relative_to(ROOT)}`). Refinements: channels {', '.join(results['channels'])}, "
        f"no prior, measured starts, at most {results['max_nfev']} evaluations.",
        "",
        head,
        "|---|" + "---|" * len(TABLE2_ROWS),
        "| paper Table 2 (nu-SVR) | " + " | ".join(
            " / ".join(f"{p:.4g}" for p in protocol.PAPER_TABLE2[k]) for k in TABLE2_ROWS) + " |",
    ]
    for row in results["rows"]:
        mark = " +" if row.get("refinement_start") == "protocol model" else ""
        lines.append(f"| {row['name']}{mark} | " + " | ".join(_cell(row["rmse"], k) for k in TABLE2_ROWS) + " |")
    lines.append("")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "reports" / "kvlcc2_attainable"), help="output folder")
    parser.add_argument("--data", default=str(protocol.DEFAULT_DATA), help="SIMMAN 2008 KVLCC2 folder")
    parser.add_argument("--weights", type=int, nargs="+", default=[3, 8, 20],
                        help="three-record refinements, one per n: every n-th sample of the 15/5 "
                             "and 20/10 S against every sample of the 10/10 S")
    parser.add_argument("--n-jobs", type=int, default=2, help="joblib workers of the refinements")
    args = parser.parse_args(argv)
    if min(args.weights) < 1:
        parser.error(f"--weights {args.weights}; expected whole numbers >= 1")
    run(Path(args.out), data_dir=Path(args.data), weights=args.weights, n_jobs=args.n_jobs)
    sys.stdout.write((Path(args.out) / "README.md").read_text(encoding="utf-8"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
