"""How close can a model of this class come to the nu-SVR paper's Table 2 on the HSVA records?

``examples/kvlcc2_nusvr_paper.py`` repeats the paper's protocol (train on the HSVA 10/5 and 30/5,
hold out the 20/5) and misses its Table 2 speed RMSE on the 10/10 S, 15/5 and 20/10 S zigzags
(issue 4). This script asks whether any model of the class ``(u', v', r') = f(u, v, r, delta)``,
replayed as that example replays (the measured rudder from the measured first state, Euler,
RMSE at full scale against the raw records), reaches those rows when it is allowed to see
more than the protocol does. Each row below sees more:

1. ``protocol``: the committed models of the paper's protocol (``models/kvlcc2_*.json``), and
   the richer basis of row 4 (:data:`RICH`) under the protocol: fitted, and fitted and refined,
   on the 10/5 and 30/5 only. These rows give the 20/5 hold-out score too (mean displacement
   RMSE over the protocol's starts, m, model scale), by which the protocol chooses its settings.
   One more row bounds the paper's method under the protocol: nu-SVR fitted on the 10/5 and
   30/5 at each of the 42 settings of the example's grid over the paper's ranges (C x gamma,
   one setting shared by the three outputs), each cell the lowest of them all (an oracle: a
   setting chosen on the validation rows); and once more with only the surge regressor's setting
   varied, the sway and yaw regressors at the DS-tuned nu-SVR's own (``models/kvlcc2_nusvr_ds.json``).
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
``results.json``. About 12 min on 2 cores (the richer basis's fit and refinement on the three is most of it).

Run (the pinned BLAS kernels of docs/numerics.md)::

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
from shipid.regression.estimators import hyperparameters  # noqa: E402
from shipid.training.sets import prepare_record, training_set  # noqa: E402
from shipid.model.ship_model import ShipModel  # noqa: E402
from shipid.identification.refine import refine_output_error  # noqa: E402

ROOT = protocol.ROOT
HSVA = [k for k in protocol.RECORDS if k.startswith("HSVA")]
TABLE2_ROWS = ("HSVA 10/10 S", "HSVA 15/5", "HSVA 20/10 S")
#: The protocol's tuned polynomial + RBF RVR: its settings are refitted on more data.
POLY_RBF_MODEL = ROOT / "models" / "kvlcc2_rvr_poly_rbf.json"
#: The protocol's DS-tuned nu-SVR (settings per output): its surge regressor's grid row.
NUSVR_DS_MODEL = ROOT / "models" / "kvlcc2_nusvr_ds.json"
#: Committed models of the protocol, by row name.
PROTOCOL_MODELS = {
    "nu-SVR, published settings": "kvlcc2_nusvr_paper.json",
    "RVR, dynamic simulation (the experiment's tuned model)": "kvlcc2_rvr_ds.json",
    "RVR poly+RBF, dynamic simulation": "kvlcc2_rvr_poly_rbf.json",
    "RVR poly+RBF, dynamic simulation + output-error": "kvlcc2_rvr_poly_rbf_oe.json",
}
CHANNELS = ("u", "v", "r")
#: A richer basis for the three-record fit: narrower RBF columns (gamma 0.2 against the tuned
#: 0.05/0.05/0.02, so finer detail) and monomials up to degree 4 (69 candidates against 34).
RICH = {k: {"gamma": 0.2, "noise_variance": None, "u_scale": 1.0, "polynomial_degree": 4} for k in "uvr"}
RICH_NAME = f"richer basis (gamma {RICH['u']['gamma']:g}, degree {RICH['u']['polynomial_degree']})"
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


def protocol_set(records: list):
    """The training set of ``records`` at the protocol's 0.15 s step."""
    return training_set(records, resample_dt=protocol.PAPER_STEP_S)


def fit_rvr(ts, settings: dict) -> ShipModel:
    return protocol.fit(ts, "rvm", settings, {}, rvr_options=protocol.poly_rvr_options(ts))


def refined(model: ShipModel, records: list, every) -> ShipModel:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return refine_output_error(model, records, every=every, channels=CHANNELS, noise_sd="misfit",
                                   fit_start=False, prior=0.0, max_nfev=MAX_NFEV)


def prepared_holdout(records: dict):
    """The protocol's 20/5 hold-out record, smoothed and resampled as its tuning scores it."""
    return prepare_record(records[protocol.HOLDOUT], resample_dt=protocol.PAPER_STEP_S)[0]


def refinement_task(name: str, fit_keys, refine_keys, every, score_keys, settings: dict,
                    data_dir: Path) -> dict:
    """One row: fit on ``fit_keys``, refine on ``refine_keys``, score on ``score_keys`` (a worker)."""
    start = time.perf_counter()
    records = protocol.load_records(data_dir)
    targets = [records[k] for k in refine_keys]
    try:
        model, began = refined(fit_rvr(protocol_set([records[k] for k in fit_keys]), settings), targets, every), "fit"
    except DivergenceError:
        # the fit's own replay diverges: refine the protocol's model instead (it replays them all)
        model, began = refined(ShipModel.load(POLY_RBF_MODEL), targets, every), "protocol model"
    row = {"name": name, "fitted_on": list(fit_keys), "refined_on": list(refine_keys),
           "every": every, "refinement_start": began, "rmse": rmse_rows(model, records, score_keys)}
    if tuple(fit_keys) == protocol.TRAIN:
        row["holdout_m"] = protocol.score_holdout(model, prepared_holdout(records))
    return {**row, "elapsed_s": time.perf_counter() - start}


def grid_task(C: float, gamma: float, ts, records: dict, base=None) -> dict:
    """One nu-SVR setting fitted on the protocol's training set ``ts`` and scored on ``records``
    (the Table 2 ones): shared by the three outputs, or with ``base`` (the settings per output)
    only the surge regressor's."""
    if base is None:
        settings = hyperparameters("nu-svr", C=C, gamma=gamma, **protocol.FIXED["nu-svr"])
    else:
        settings = {o: {**base[o], **({"C": C, "gamma": gamma} if o == "u" else {})} for o in base}
    model = protocol.fit(ts, "nu-svr", settings, {})
    return {"C": C, "gamma": gamma, "rmse": rmse_rows(model, records, TABLE2_ROWS)}


def best_of_grid(grid: list) -> dict:
    """The lowest RMSE of each record and channel over the grid, and the setting that gave it."""
    rmse, where = {}, {}
    for key in TABLE2_ROWS:
        scored = [g for g in grid if isinstance(g["rmse"][key], dict)]
        if not scored:
            rmse[key], where[key] = "diverged", None
            continue
        best = {c: min(scored, key=lambda g: g["rmse"][key][c]) for c in CHANNELS}
        rmse[key] = {c: best[c]["rmse"][key][c] for c in CHANNELS}
        where[key] = {c: {"C": best[c]["C"], "gamma": best[c]["gamma"]} for c in CHANNELS}
    return {"rmse": rmse, "settings": where}


def run(out: Path, *, data_dir: Path, weights, n_jobs: int) -> dict:
    started = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    records = protocol.load_records(data_dir)
    settings = ShipModel.load(POLY_RBF_MODEL).provenance["hyperparameters"]
    rows = []
    holdout = prepared_holdout(records)
    for name, file in PROTOCOL_MODELS.items():
        model = ShipModel.load(ROOT / "models" / file)
        rows.append({"name": f"protocol: {name}", "fitted_on": list(protocol.TRAIN),
                     "rmse": rmse_rows(model, records, TABLE2_ROWS),
                     "holdout_m": protocol.score_holdout(model, holdout)})
    ts_train = protocol_set([records[k] for k in protocol.TRAIN])
    rich = fit_rvr(ts_train, RICH)
    rows.append({"name": f"protocol: RVR poly+RBF, {RICH_NAME}", "fitted_on": list(protocol.TRAIN),
                 "rmse": rmse_rows(rich, records, TABLE2_ROWS), "holdout_m": protocol.score_holdout(rich, holdout)})
    points = [(C, gamma) for C in protocol.FULL_C for gamma in protocol.FULL_GAMMA]
    table2 = {k: records[k] for k in TABLE2_ROWS}
    grid = Parallel(n_jobs=n_jobs)(delayed(grid_task)(C, gamma, ts_train, table2) for C, gamma in points)
    rows.append({"name": f"protocol: nu-SVR, the lowest of each cell over a grid of the paper's ranges "
                         f"({len(grid)} settings of C x gamma shared by the outputs; an oracle, chosen "
                         "on these rows)",
                 "fitted_on": list(protocol.TRAIN), **best_of_grid(grid)})
    ds = ShipModel.load(NUSVR_DS_MODEL).provenance["hyperparameters"]
    surge_grid = Parallel(n_jobs=n_jobs)(delayed(grid_task)(C, gamma, ts_train, table2, ds)
                                         for C, gamma in points)
    rows.append({"name": f"protocol: nu-SVR, dynamic simulation (`{NUSVR_DS_MODEL.relative_to(ROOT)}`) with its surge "
                         f"regressor's C x gamma varied over the same {len(surge_grid)}, the lowest of each "
                         "cell (an oracle)",
                 "fitted_on": list(protocol.TRAIN), **best_of_grid(surge_grid)})
    ts_all = protocol_set([records[k] for k in HSVA])
    nu = protocol.fit(ts_all, "nu-svr", hyperparameters("nu-svr", **protocol.PAPER_SETTINGS), {})
    rows.append({"name": "one-step, all six: nu-SVR, published settings", "fitted_on": HSVA,
                 "rmse": rmse_rows(nu, records, TABLE2_ROWS)})
    rvr = fit_rvr(ts_all, settings)
    rows.append({"name": "one-step, all six: RVR poly+RBF", "fitted_on": HSVA,
                 "rmse": rmse_rows(rvr, records, TABLE2_ROWS)})
    def every_of(w):
        return tuple(1 if k == "HSVA 10/10 S" else w for k in TABLE2_ROWS)

    tasks = [("+ output error, all six: RVR poly+RBF", HSVA, HSVA, EVERY, TABLE2_ROWS, settings)]
    tasks += [(f"protocol: RVR poly+RBF, {RICH_NAME} + output error", protocol.TRAIN, protocol.TRAIN,
               EVERY, TABLE2_ROWS, RICH)]
    tasks += [(f"fit + output error, the three (10/10 S x{w}): RVR poly+RBF", TABLE2_ROWS, TABLE2_ROWS,
               every_of(w), TABLE2_ROWS, settings) for w in weights]
    tasks += [(f"fit + output error, the three (10/10 S x{RICH_WEIGHT}): RVR poly+RBF, {RICH_NAME}",
               TABLE2_ROWS, TABLE2_ROWS, every_of(RICH_WEIGHT), TABLE2_ROWS, RICH)]
    tasks += [(f"in-sample: RVR poly+RBF fitted and refined on {k} alone", (k,), (k,), EVERY, (k,), settings)
              for k in TABLE2_ROWS]
    # the longest task (the richer basis on the three, about 10 min) first, so that two workers
    # share the rest; the rows keep the order above
    first = sorted(range(len(tasks)), key=lambda i: not (tasks[i][5] is RICH and tasks[i][1] == TABLE2_ROWS))
    done = Parallel(n_jobs=n_jobs)(delayed(refinement_task)(*tasks[i], data_dir) for i in first)
    rows += [row for _, row in sorted(zip(first, done), key=lambda pair: pair[0])]
    rows.sort(key=lambda row: not row["name"].startswith("protocol:"))  # the protocol's rows first
    results = {"created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
               "settings": settings, "channels": CHANNELS, "max_nfev": MAX_NFEV, "weights": list(weights),
               "paper_table2": {k: protocol.PAPER_TABLE2[k] for k in TABLE2_ROWS}, "rows": rows, "nu_svr_grid": grid,
               "nu_svr_surge_grid": surge_grid,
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
    head = "| fit | " + " | ".join(TABLE2_ROWS) + " | 20/5 hold-out (m) |"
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
        "|---|" + "---|" * (len(TABLE2_ROWS) + 1),
        "| paper Table 2 (nu-SVR) | " + " | ".join(
            " / ".join(f"{p:.4g}" for p in protocol.PAPER_TABLE2[k]) for k in TABLE2_ROWS) + " | |",
    ]
    for row in results["rows"]:
        mark = " +" if row.get("refinement_start") == "protocol model" else ""
        hold = f"{row['holdout_m']:.3f}" if "holdout_m" in row else ""
        lines.append(f"| {row['name']}{mark} | " + " | ".join(_cell(row["rmse"], k) for k in TABLE2_ROWS)
                     + f" | {hold} |")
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
