"""Identification benchmark: the KCS model (three outputs, 465 samples) and turn simulations (issue 4).

Work measured, each in a child process on one thread (see benchmarks/README.md):

- ``identify``: fit the three regressors of the RVM paper's KCS training set (465 samples of the
  noisy -10/-10 and -20/-20 virtual-tank zigzags, paper Table 7 settings) and reduce them to a
  ShipModel: shipid's RVR against scikit-learn's SVR and NuSVR.
- ``turn700``: the paper's test simulation, the -35 deg turn of 700 samples (69.9 s at 0.1 s),
  replayed through the identified model (RK4, 0.05 s): the paper reports RVM 0.749 s against
  eps-SVR 4.307 s for this prediction.
- ``turn700s``: a 700 s turn (7,000 steps of 0.1 s, Euler), the same model.
- ``sklearn``: the same 700-sample Euler simulation evaluating the fitted scikit-learn SVRs with
  ``estimator.predict`` at every step (what a user of scikit-learn alone would run).

Row ``rvm + output-error``: the project's KCS model (``models/kcs_rvr.json``): the RVR with the
polynomial dictionary and that model's settings, then refined by output error on the same
training samples (:func:`shipid.identification.pipeline.identify_like`); "identify" is its training set
(smoothing splines, a few ms), fit and refinement.
"""
from __future__ import annotations

import math
import time

from _harness import Section, fmt_ratio, fmt_seconds, ratio

TITLE = "Identification and simulation: KCS model, RVR vs SVR/NuSVR"
METHODS = ("rvm", "eps-svr", "nu-svr")
#: The project's KCS model: settings and refinement options repeated from its provenance.
REFINED = "rvm + output-error"
SAVED_MODEL = "models/kcs_rvr.json"
PAPER_SETTINGS = {
    "rvm": {"gamma": (0.09, 0.08, 0.01)},
    "eps-svr": {"C": (1e3, 4e3, 150), "gamma": (1e-2, 1e-2, 1e-2), "epsilon": (1e-3, 1e-2, 1e-2)},
    "nu-svr": {"C": (1e3, 1e3, 400), "gamma": (1e-2, 1e-4, 1e-3), "nu": 0.5},
}


def _records():
    from shipid.tank import run_maneuver

    return [run_maneuver("kcs", "zigzag -10 -10", noise=True, seed=1),
            run_maneuver("kcs", "zigzag -20 -20", noise=True, seed=2)]


def _training_set():
    from shipid.training.sets import training_set

    return training_set(_records(), window=[(0.0, 72.85), (0.0, 84.35)], every=[4, 3], pairing="next")


def _refined_model():
    """Identify and refine like the saved KCS model; returns (model, seconds)."""
    from pathlib import Path

    from shipid.identification.pipeline import identify_like
    from shipid.model.ship_model import ShipModel

    saved = ShipModel.load(Path(__file__).resolve().parents[1] / SAVED_MODEL)
    records = {rec.meta.maneuver: rec for rec in _records()}
    start = time.perf_counter()
    model = identify_like(saved, records)
    return model, time.perf_counter() - start


def job(method: str, work: str) -> dict:
    """One measurement (run by the harness in a child process)."""
    import warnings

    import numpy as np

    from shipid.identification.identify import model_from_training_set
    from shipid.regression.estimators import hyperparameters, make_estimator

    warnings.simplefilter("ignore")
    if method == REFINED:
        if work == "sklearn":
            raise ValueError("work 'sklearn' has no refined counterpart")
        model, fit_s = _refined_model()
    else:
        ts = _training_set()
        settings = hyperparameters(method, **PAPER_SETTINGS[method])
        start = time.perf_counter()
        model = model_from_training_set(ts, method, settings=settings, integrator="rk4", dt=0.05)
        fit_s = time.perf_counter() - start
    out = {"fit_s": fit_s, "n_vectors": sum(e.n_vectors for e in model.expansions.values()),
           "samples": model.provenance["samples"]}
    if work == "identify":
        return out
    t = np.arange(700) * 0.1
    delta = np.minimum(math.radians(35.0), math.radians(14.28) * t)
    if work == "turn700":
        start = time.perf_counter()
        with np.errstate(all="ignore"):
            model.simulate_rudder(t, delta)
        out["simulate_s"] = time.perf_counter() - start
        return out
    if work == "turn700s":
        t = np.arange(7001) * 0.1
        delta = np.minimum(math.radians(35.0), math.radians(14.28) * t)
        euler = model.__class__.from_dict({**model.to_dict(), "integrator": {"method": "euler", "dt": 0.1}})
        start = time.perf_counter()
        with np.errstate(all="ignore"):
            euler.simulate_rudder(t, delta)
        out["simulate_s"] = time.perf_counter() - start
        return out
    if work == "sklearn":
        # The same Euler replay of 700 samples, each acceleration by estimator.predict.
        estimators, scalers = [], []
        mx, sx = ts.X.mean(0), ts.X.std(0)
        for j, o in enumerate("uvr"):
            y = ts.Y[:, j]
            est = make_estimator(method, settings[o]).fit((ts.X - mx) / sx, (y - y.mean()) / y.std())
            estimators.append(est)
            scalers.append((y.mean(), y.std()))
        s = np.array([ts.initial_state.get("u0", 2.0), 0, 0, 0, 0, 0], float)
        start = time.perf_counter()
        with np.errstate(all="ignore"):
            for k in range(699):
                z = ((np.array([s[0], s[1], s[2], delta[k]]) - mx) / sx)[None, :]
                acc = [m + sd * e.predict(z)[0] for e, (m, sd) in zip(estimators, scalers)]
                c, sn = math.cos(s[3]), math.sin(s[3])
                s = s + 0.1 * np.array([acc[0], acc[1], acc[2], s[2], s[0] * c - s[1] * sn, s[0] * sn + s[1] * c])
        out["simulate_s"] = time.perf_counter() - start
        return out
    raise ValueError(f"work {work!r}; expected identify, turn700, turn700s or sklearn")


def run(ctx) -> list[Section]:
    """Time identification and simulations of each regressor; ratios against RVR."""
    reps = 1 if ctx.quick else 5
    results = {}
    for method in METHODS + (REFINED,):
        works = ("identify", "turn700", "turn700s") + (("sklearn",) if method != REFINED else ())
        for work in works:
            ctx.log(f"  {method:8s} {work}: {reps} run(s)")
            results[method, work] = ctx.run("bench_identify.py:job", {"method": method, "work": work},
                                             repeats=reps)
    rows = []
    for method in METHODS + (REFINED,):
        ident = results[method, "identify"]
        sims = [results.get((method, w)) for w in ("turn700", "turn700s", "sklearn")]
        rows.append([
            method,
            str(int(ident.get("n_vectors"))) if ident.ok else ident.describe(),
            fmt_seconds(ident.get("fit_s")),
            *["-" if r is None else (fmt_seconds(r.get("simulate_s")) if r.ok else r.describe()) for r in sims],
        ])
    ratios = []
    for base, name in (("rvm", "RVR"), (REFINED, REFINED)):
        fit = results[base, "identify"].get("fit_s")
        for method in ("eps-svr", "nu-svr"):
            ratios.append([
                f"{method} / {name}",
                fmt_ratio(ratio(results[method, "identify"].get("fit_s"), fit)),
                *[fmt_ratio(ratio(results[method, w].get("simulate_s"), results[base, w].get("simulate_s")))
                  for w in ("turn700", "turn700s")],
                fmt_ratio(ratio(results[method, "sklearn"].get("simulate_s"),
                                results[base, "turn700"].get("simulate_s"))),
            ])
    notes = [
        f"Median of {reps} child runs each, one thread. KCS virtual tank, 465 training samples, "
        "paper Table 7 settings; the RVR's times include its marginal-likelihood fit of all three outputs.",
        "Paper (their machine): prediction of u, v, r on the test maneuvers RVM 0.749 s, eps-SVR 4.307 s, "
        "nu-SVR 3.985 s.",
        "A diverging model (the -35 turn is outside the training envelope) still runs all steps: timings stand.",
        f"Row '{REFINED}': the project's KCS model ({SAVED_MODEL}: polynomial-dictionary RVR with its "
        "settings, then output-error refinement on the same 465 samples); 'vectors' counts relevance "
        "vectors without the monomials; 'identify' is fit plus refinement.",
    ]
    return [
        Section("Identification (KCS, 465 samples) and turn simulations",
                headers=["regressor", "vectors (u+v+r)", "identify", "700-sample turn (RK4 0.05 s)",
                         "700 s turn (Euler 0.1 s)", "700-sample turn with sklearn predict()"],
                rows=rows, notes=notes),
        Section("Ratios against the RVR (higher = RVR faster)",
                headers=["", "identify", "700-sample turn", "700 s turn", "sklearn predict() vs RVR model"],
                rows=ratios),
    ]
