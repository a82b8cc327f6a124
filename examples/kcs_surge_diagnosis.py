"""Where the surge (u) error of the KCS RVM-paper protocol comes from (issue 4).

The protocol, records and scoring are those of ``examples/kcs_rvm_paper.py`` (train on parts of
the noisy -10/-10 and -20/-20 zigzags, 465 samples; test on the 20/20 zigzag and the -35 turn);
the RVR settings are the polynomial-dictionary ones of ``tests/test_identify.py``
(``KCS_POLY_SETTINGS``, found by the example's hold-out search at noise seed 0). For noise seeds
0, 1, 2 the script writes three tables:

(a) the 20/20 and -35 turn u MSE when the training records carry no sensor noise, with spline
    targets and with the tank's exact accelerations (the MMG right-hand side at the recorded
    state and rudder), against the noise-free tank;
(b) the error of the training du/dt targets against the tank's exact accelerations for several
    spline cutoffs, with and without noise, and the 20/20 u MSE of a model whose u targets use
    that cutoff (the v, r targets keep 0.7 L/U);
(c) how the 20/20 u error of the noisy-record model builds up over the maneuver: mean and RMS per
    time window, level (mean) against fluctuation, the best time shift, and a surge-only replay
    (the model's u' integrated along the tank's true v, r, delta) that isolates the u regressor.

Usage::

    .venv/bin/python examples/kcs_surge_diagnosis.py --out reports/kcs [--seeds 0 1 2]
"""
from __future__ import annotations

import argparse
import importlib.util
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from shipid.identification.identify import fit_expansion, model_from_training_set
from shipid.training.sets import training_set
from shipid.model.ship_model import ShipModel
from shipid.tank import get_ship, run_maneuver
from shipid.tank.mmg import make_derivative

#: tests/test_identify.py KCS_POLY_SETTINGS (poly3+rbf RVR tuned on the -15/-15 hold-out, seed 0).
SETTINGS = {
    "u": {"gamma": 0.03, "noise_variance": 0.1, "u_scale": 1.0, "polynomial_degree": 3},
    "v": {"gamma": 0.0, "noise_variance": 0.03, "u_scale": 3.0, "polynomial_degree": 3},
    "r": {"gamma": 0.1, "noise_variance": 0.01, "u_scale": 3.0, "polynomial_degree": 3},
}
CUTOFFS_LU = (0.2, 0.35, 0.5, 0.7, 1.0, 1.5, 2.0)
PAPER_ZZ_U = 3.27e-6
#: u-regressor grid of the "any u setting" columns: gamma (0 = polynomial only) x noise variance.
U_GRID = [{"gamma": g, "noise_variance": nv, "u_scale": 1.0, "polynomial_degree": 3}
          for g in (0.0, 0.03, 0.1, 0.3) for nv in (1e-3, 0.01, 0.1, 0.3)]
WINDOWS_S = ((0, 5), (5, 10), (10, 20), (20, 30), (30, 40), (40, 50), (50, 62))


def _paper_example():
    path = Path(__file__).resolve().parent / "kcs_rvm_paper.py"
    spec = importlib.util.spec_from_file_location("kcs_rvm_paper", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def exact_accelerations(record) -> np.ndarray:
    """(n, 3) du/dt, dv/dt, dr/dt of the tank's MMG model at a noise-free record's samples."""
    f = make_derivative(get_ship(record.meta.ship.lower()), record.meta.extra["n_rps"])
    return np.array([f(u, v, r, psi, d)[:3]
                     for u, v, r, psi, d in zip(record.u, record.v, record.r, record.psi, record.delta)])


def exact_training_set(ex, template, clean, pairing):
    """The protocol's samples with noise-free inputs and the tank's exact accelerations."""
    X, Y = [], []
    for k, rec in enumerate(clean):
        acc = exact_accelerations(rec)
        inputs = np.column_stack([rec.u, rec.v, rec.r, rec.delta])
        if pairing == "next":
            inputs = np.column_stack([inputs[:-1, :3], inputs[1:, 3]])
            acc = acc[:-1]
        t = rec.t[: len(acc)]
        t0, t1 = ex.WINDOWS[k]
        index = np.flatnonzero((t >= t0) & (t <= t1))[:: ex.EVERY[k]]
        X.append(inputs[index])
        Y.append(acc[index])
    return replace(template, X=np.vstack(X), Y=np.vstack(Y), pairing=pairing)


def u_grid_scores(model, ts, truth) -> list:
    """20/20 u MSE against the tank for every u setting of :data:`U_GRID` (v, r kept)."""
    scores = []
    for params in U_GRID:
        u = fit_expansion(ts, "u", "rvm", params)
        trial = ShipModel(expansions={**model.expansions, "u": u}, ship=model.ship, lpp=model.lpp,
                          scale=model.scale, method=model.method, dt=model.dt,
                          envelope_low=model.envelope_low, envelope_high=model.envelope_high,
                          initial_state=model.initial_state, provenance=dict(model.provenance))
        try:
            pred = trial.simulate(truth, warn=False)
            scores.append(float(np.mean((pred.u - truth.u) ** 2)))
        except Exception:  # a diverged or invalid simulation scores inf (ModelError, RecordError)
            scores.append(float("inf"))
    return scores


def diagnose(ex, seed: int) -> dict:
    train, _, tests, truth = ex.make_data(seed)
    clean = [run_maneuver("kcs", r.meta.maneuver) for r in train]
    lu = train[0].meta.lpp / float(np.median(train[0].u[:10]))

    def tset(records, cutoff_lu, pairing="next"):
        return training_set(records, window=ex.WINDOWS, every=ex.EVERY, pairing=pairing,
                            cutoff_period=cutoff_lu * lu)

    def fit(ts):
        return model_from_training_set(ts, "rvm", settings=SETTINGS, integrator="rk4", dt=0.05)

    def u_scores(ts, measured=tests):
        model = fit(ts)
        res = ex.score_model(model, measured, truth)
        zz = res["zigzag_mse_truth"]
        tc = res["turn_mse_truth"]
        grid = u_grid_scores(model, ts, truth["zigzag"])
        return {"zz_truth": None if zz is None else zz[0], "turn_truth": None if tc is None else tc[0],
                "zz_measured": None if res["zigzag_mse_measured"] is None else res["zigzag_mse_measured"][0],
                "grid_min": float(np.min(grid)), "grid_median": float(np.median(grid))}

    out = {"seed": seed,
           "floor": float(np.mean((tests["zigzag"].u - truth["zigzag"].u) ** 2))}
    ts = tset(train, 0.7)
    out["a"] = {
        "noisy records, spline 0.7 L/U (as committed)": u_scores(ts),
        "noisy records, spline 0.2 L/U": u_scores(tset(train, 0.2)),
        "noise-free records, spline 0.7 L/U": u_scores(tset(clean, 0.7), truth),
        "noise-free records, spline 0.2 L/U": u_scores(tset(clean, 0.2), truth),
        "noise-free, exact accelerations, pairing next": u_scores(exact_training_set(ex, ts, clean, "next"), truth),
        "noise-free, exact accelerations, pairing same": u_scores(exact_training_set(ex, ts, clean, "same"), truth),
    }
    exact = exact_training_set(ex, ts, clean, "next").Y[:, 0]
    out["exact_std"] = float(exact.std())
    rows = []
    for c in CUTOFFS_LU:
        noisy, free = tset(train, c), tset(clean, c)
        e, e0 = noisy.Y[:, 0] - exact, free.Y[:, 0] - exact
        mixed = replace(ts, Y=np.column_stack([noisy.Y[:, 0], ts.Y[:, 1:]]))
        rows.append({"cutoff_lu": c, "noisy_mean": float(e.mean()), "noisy_rms": float(np.sqrt(np.mean(e**2))),
                     "free_mean": float(e0.mean()), "free_rms": float(np.sqrt(np.mean(e0**2))),
                     "zz_truth": ex.score_model(fit(mixed), tests, truth)["zigzag_mse_truth"][0]})
    out["b"] = rows

    model = fit(ts)
    zz, tr = tests["zigzag"], truth["zigzag"]
    pred = model.simulate(zz)
    t, err = tr.t, pred.u - tr.u
    mse = float(np.mean(err**2))
    out["c_windows"] = []
    for a, b in WINDOWS_S:
        k = (t >= a) & (t < b)
        out["c_windows"].append({"window": (a, b), "mean": float(err[k].mean()),
                                 "rms": float(np.sqrt(np.mean(err[k] ** 2))),
                                 "share": float(np.sum(err[k] ** 2) / np.sum(err**2))})
    inner = (t > 2) & (t < t[-1] - 2)
    shifts = np.round(np.arange(-2.0, 2.01, 0.1), 1)
    shifted = [float(np.mean((np.interp(t + s, t, pred.u) - tr.u)[inner] ** 2)) for s in shifts]
    best = int(np.argmin(shifted))
    start_true = model.simulate(zz, state0=tr.state()[0])
    out["c"] = {"mse": mse, "mean": float(err.mean()), "var": float(err.var()),
                "shift_s": float(shifts[best]), "shift_mse": shifted[best],
                "unshifted_inner_mse": float(np.mean(err[inner] ** 2)),
                "true_start_mse": float(np.mean((start_true.u - tr.u) ** 2)),
                "surge_only_mse": float(np.mean((surge_only(model, tr) - tr.u) ** 2)),
                "u0_noise": float(zz.u[0] - tr.u[0])}
    return out


def surge_only(model, truth) -> np.ndarray:
    """u from the model's u' (RK4 at the record step) along the tank's v, r and the next rudder."""
    t = truth.t
    u = np.empty_like(t)
    u[0] = truth.u[0]
    for k in range(t.size - 1):
        h, d = t[k + 1] - t[k], truth.delta[k + 1]

        def f(w, uu):
            return model.accelerations(uu, (1 - w) * truth.v[k] + w * truth.v[k + 1],
                                       (1 - w) * truth.r[k] + w * truth.r[k + 1], d)[0]

        k1 = f(0.0, u[k])
        k2 = f(0.5, u[k] + 0.5 * h * k1)
        k3 = f(0.5, u[k] + 0.5 * h * k2)
        k4 = f(1.0, u[k] + h * k3)
        u[k + 1] = u[k] + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return u


def g(x):
    return "-" if x is None else f"{x:.3g}"


def report(results) -> str:
    seeds = [r["seed"] for r in results]
    head = ", ".join(f"seed {s}" for s in seeds)
    lines = ["# KCS RVM-paper protocol: where the surge (u) error comes from", "",
             "Settings: tests/test_identify.py `KCS_POLY_SETTINGS` (poly3+RBF RVR). MSE in (m/s)^2; "
             "'truth' = against the noise-free tank, 'meas.' = against the noisy test record. "
             f"The paper's RVM 20/20 u MSE is {PAPER_ZZ_U:.3g}.", "",
             "## (a) Without sensor noise in the training records", "",
             "Same v, r settings; the last two columns refit only the u regressor over a grid of "
             f"{len(U_GRID)} settings (gamma 0/0.03/0.1/0.3 x noise variance 1e-3/0.01/0.1/0.3) and "
             "replay the noise-free 20/20 from the tank's state: scored on the test itself, so what "
             "the data allow at best, not a legitimate selection.", "",
             f"| training data | 20/20 u MSE truth ({head}) | -35 turn u MSE truth ({head}) "
             f"| 20/20 u, best u setting of the grid ({head}) | median of the grid ({head}) |",
             "|---|---|---|---|---|"]
    for name in results[0]["a"]:
        lines.append(f"| {name} | " + " | ".join(" / ".join(g(r["a"][name][key]) for r in results)
                                                for key in ("zz_truth", "turn_truth", "grid_min", "grid_median")) + " |")
    meas = " / ".join(g(r["a"]["noisy records, spline 0.7 L/U (as committed)"]["zz_measured"]) for r in results)
    floor = " / ".join(g(r["floor"]) for r in results)
    lines += ["", f"The noisy-record model's 20/20 u MSE against the noisy record: {meas}. The sensor "
              f"noise of the 20/20 record alone, mean (u_measured - u_tank)^2, is {floor}: no "
              "prediction's MSE against that record falls much below it.", "",
              "## (b) Training du/dt targets against the tank's exact accelerations (465 samples)", "",
              f"Exact du/dt std over the samples: {' / '.join('%.0f' % (1e4 * r['exact_std']) for r in results)} "
              "e-4 m/s^2 (seeds " + ", ".join(map(str, seeds)) + ").", "",
              "| u cutoff L/U | noisy: mean / rms error e-4 m/s^2 | noise-free spline: mean / rms e-4 m/s^2 "
              f"| 20/20 u MSE truth, u targets at this cutoff ({head}) |", "|---|---|---|---|"]
    for i, c in enumerate(CUTOFFS_LU):
        rows = [r["b"][i] for r in results]
        lines.append(f"| {c:g} | " + ", ".join(f"{1e4 * b['noisy_mean']:+.2f} / {1e4 * b['noisy_rms']:.1f}" for b in rows)
                     + " | " + ", ".join(f"{1e4 * b['free_mean']:+.2f} / {1e4 * b['free_rms']:.1f}" for b in rows)
                     + " | " + " / ".join(g(b["zz_truth"]) for b in rows) + " |")
    lines += ["", "## (c) Build-up of the 20/20 u error (noisy-record model, against the tank)", "",
              f"| time window s | mean error e-3 m/s ({head}) | rms e-3 m/s | share of the MSE |", "|---|---|---|---|"]
    for i, (a, b) in enumerate(WINDOWS_S):
        w = [r["c_windows"][i] for r in results]
        lines.append(f"| {a}-{b} | " + " / ".join(f"{1e3 * x['mean']:+.1f}" for x in w) + " | "
                     + " / ".join(f"{1e3 * x['rms']:.1f}" for x in w) + " | "
                     + " / ".join(f"{100 * x['share']:.0f}%" for x in w) + " |")
    lines += ["", f"| quantity ({head}) | value |", "|---|---|"]
    for key, label in (("mse", "u MSE"), ("mean", "mean error m/s"), ("var", "variance of the error"),
                       ("u0_noise", "noise on the initial u m/s"), ("true_start_mse", "u MSE started from the noise-free state"),
                       ("shift_s", "best time shift s"), ("shift_mse", "u MSE at the best shift (2 s trimmed)"),
                       ("unshifted_inner_mse", "u MSE unshifted (2 s trimmed)"),
                       ("surge_only_mse", "u MSE of the surge-only replay (true v, r, delta)")):
        lines.append(f"| {label} | " + " / ".join(g(r["c"][key]) for r in results) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default="reports/kcs")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = parser.parse_args(argv)
    ex = _paper_example()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        results = [diagnose(ex, s) for s in args.seeds]
    text = report(results)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "kcs_surge_diagnosis.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
