"""The Sinc experiment of Meng et al. (2023), Sec. 4.1 (SPEC.md 1a): RVR against eps-SVR and nu-SVR.

Protocol: x in [-20, 20] step 0.2 (201 points), y = sin(x)/x plus white noise of variance 0.02;
odd-numbered samples (1st, 3rd, ...) train (101), even-numbered test (100); the paper's three
settings per method; medians over noise seeds.

Writes ``<out>/sinc_table.md`` (median number of vectors, test MSE against the noisy and the
noise-free targets, fit and predict times, next to the published numbers) and
``<out>/sinc_fig5.png`` (data, truth, predictions, relevance vectors and the 95 % band, like the
paper's Fig. 5).

libsvm is very slow at C = 1e5 (one fit of Exp. (2) or (3) takes 20 s to 500 s on 2 cores), so the
SVRs can run on fewer seeds (``--svr-seeds``) or skip those settings (``--skip-slow-svr``); the
table says how many seeds each row used.

    python examples/sinc_benchmark.py --seeds 20 --svr-seeds 3 --out reports/sinc
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from sklearn.svm import SVR, NuSVR

from shipid import RVR

SETTINGS = {  # SPEC.md 1a table
    "RVR": [dict(gamma=0.1), dict(gamma=0.5), dict(gamma=1.0)],
    "eps-SVR": [dict(C=1e4, gamma=0.1, epsilon=0.01), dict(C=1e5, gamma=0.5, epsilon=0.1),
                dict(C=1e5, gamma=0.8, epsilon=1e-5)],
    "nu-SVR": [dict(C=1e4, gamma=0.1, nu=0.5), dict(C=1e5, gamma=0.5, nu=0.3),
               dict(C=1e5, gamma=0.8, nu=0.2)],
}
PUBLISHED = {  # vectors and test MSE, Exp. (1) / (2) / (3)
    "RVR": ([6, 12, 17], [0.0338, 0.0305, 0.0305]),
    "eps-SVR": ([99, 72, 101], [0.0368, 0.0431, 0.0846]),
    "nu-SVR": ([69, 80, 91], [0.0348, 0.0417, 0.1000]),
}
NOISE_VARIANCE = 0.02


def sinc_data(seed: int):
    """Train and test sets of the protocol for one noise seed."""
    x = np.linspace(-20.0, 20.0, 201)
    truth = np.sinc(x / np.pi)
    y = truth + np.random.default_rng(seed).normal(0.0, np.sqrt(NOISE_VARIANCE), x.size)
    return x[0::2, None], y[0::2], x[1::2, None], y[1::2], truth[1::2]


def make(method: str, params: dict):
    if method == "RVR":
        return RVR(**params)
    if method == "eps-SVR":
        return SVR(kernel="rbf", **params)
    return NuSVR(kernel="rbf", **params)


def n_vectors(model) -> int:
    return len(model.relevance_) if isinstance(model, RVR) else len(model.support_)


def run_one(method: str, params: dict, seed: int) -> dict:
    Xtr, ytr, Xte, yte, fte = sinc_data(seed)
    model = make(method, params)
    t0 = time.perf_counter()
    model.fit(Xtr, ytr)
    t1 = time.perf_counter()
    pred = model.predict(Xte)
    t2 = time.perf_counter()
    return dict(vectors=n_vectors(model), mse_noisy=float(np.mean((pred - yte) ** 2)),
                mse_clean=float(np.mean((pred - fte) ** 2)), fit_s=t1 - t0, predict_s=t2 - t1,
                model=model)


def table(results: dict) -> str:
    lines = [
        "# Sinc experiment (Meng et al. 2023, Sec. 4.1; SPEC.md 1a)",
        "",
        "Medians over noise seeds. MSE noisy: against the noisy test targets (the paper's MSE; "
        f"it cannot fall much below the noise variance {NOISE_VARIANCE}); MSE clean: against "
        "the noise-free sinc.",
        "",
        "| method | Exp. | setting | seeds | vectors | published vectors | MSE noisy | "
        "published MSE | MSE clean | fit (s) | predict (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for method, per_exp in results.items():
        for k, rows in enumerate(per_exp):
            setting = ", ".join(f"{key} {value:g}" for key, value in SETTINGS[method][k].items())
            pub_v, pub_mse = PUBLISHED[method][0][k], PUBLISHED[method][1][k]
            if not rows:
                lines.append(f"| {method} | ({k + 1}) | {setting} | skipped | - | {pub_v} | - | "
                             f"{pub_mse} | - | - | - |")
                continue
            med = {key: float(np.median([r[key] for r in rows]))
                   for key in ("vectors", "mse_noisy", "mse_clean", "fit_s", "predict_s")}
            lines.append(
                f"| {method} | ({k + 1}) | {setting} | {len(rows)} | {med['vectors']:g} | {pub_v} | "
                f"{med['mse_noisy']:.4f} | {pub_mse} | {med['mse_clean']:.4f} | "
                f"{med['fit_s']:.3g} | {med['predict_s']:.2g} |")
    lines += ["", "Published RVM train + predict time: 0.286 s in all three experiments."]
    return "\n".join(lines) + "\n"


def figure(results: dict, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    Xtr, ytr, _, _, _ = sinc_data(0)
    grid = np.linspace(-20, 20, 801)[:, None]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), sharey=True)
    for k, ax in enumerate(axes):
        rvr = results["RVR"][k][0]["model"]            # seed 0
        mean, std = rvr.predict(grid, return_std=True)
        ax.fill_between(grid[:, 0], mean - 1.96 * std, mean + 1.96 * std, color="C0", alpha=0.2,
                        label="RVR 95 % band")
        ax.plot(grid[:, 0], np.sinc(grid[:, 0] / np.pi), "k--", lw=1, label="sin(x)/x")
        ax.plot(Xtr[:, 0], ytr, ".", color="0.5", ms=4, label="training data")
        ax.plot(grid[:, 0], mean, "C0", lw=1.5, label=f"RVR ({len(rvr.relevance_)} RVs)")
        ax.plot(rvr.relevance_vectors_[:, 0], ytr[rvr.relevance_], "o", mfc="none", mec="C3",
                ms=9, label="relevance vectors")
        for j, method in enumerate(("eps-SVR", "nu-SVR")):
            rows = results[method][k]
            if rows:
                ax.plot(grid[:, 0], rows[0]["model"].predict(grid), f"C{j + 1}", lw=1,
                        label=f"{method} ({rows[0]['vectors']} SVs)")
        ax.set_title(f"Exp. ({k + 1}): RVR gamma {SETTINGS['RVR'][k]['gamma']:g}")
        ax.set_xlabel("x")
        ax.legend(fontsize=7, loc="upper right")
    axes[0].set_ylabel("y")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20, help="noise seeds for the RVR (default 20)")
    parser.add_argument("--svr-seeds", type=int, default=None,
                        help="noise seeds for the SVRs (default: --seeds)")
    parser.add_argument("--skip-slow-svr", action="store_true",
                        help="skip the SVR settings with C = 1e5 (Exp. 2 and 3)")
    parser.add_argument("--out", type=Path, default=Path("reports/sinc"))
    args = parser.parse_args(argv)
    svr_seeds = args.seeds if args.svr_seeds is None else args.svr_seeds

    results = {}
    for method, settings in SETTINGS.items():
        results[method] = []
        for params in settings:
            seeds = args.seeds if method == "RVR" else svr_seeds
            if method != "RVR" and args.skip_slow_svr and params["C"] >= 1e5:
                seeds = 0
            results[method].append([run_one(method, params, seed) for seed in range(seeds)])
    args.out.mkdir(parents=True, exist_ok=True)
    text = table(results)
    (args.out / "sinc_table.md").write_text(text, encoding="utf-8")
    figure(results, args.out / "sinc_fig5.png")
    print(text)
    print(f"wrote {args.out / 'sinc_table.md'} and {args.out / 'sinc_fig5.png'}")


if __name__ == "__main__":
    main()
