"""Measured against predicted: channel errors, maneuver metrics and comparison plots.

For every record, the model replays the record's rudder from the record's first state (a record
at another scale is converted by Froude similarity and the prediction returned at the record's
scale), and the prediction is compared with the record over the whole free-running simulation.
"""
from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from shipid.errors import ExtrapolationWarning, RecordError
from shipid.records.record import Record

__all__ = ["ERROR_CHANNELS", "evaluate", "evaluate_record", "figure_name", "plot_comparison",
           "summary_table"]

#: Channels whose errors are reported (SI units: m/s, m/s, rad/s, rad).
ERROR_CHANNELS = ("u", "v", "r", "psi")


def _metrics(record: Record) -> dict:
    from shipid.evaluation.metrics import maneuver_metrics

    try:
        return maneuver_metrics(record)
    except (RecordError, ValueError) as err:
        return {"file": record.label, "error": str(err)}


def evaluate_record(model, record: Record, *, uncertainty: bool | None = None, level: float = 0.95,
                    n_samples: int = 200, plot: str | Path | None = None):
    """Compare a model's free-running prediction with one record.

    Parameters
    ----------
    model : ShipModel
    record : Record
    uncertainty : bool, optional
        Compute the uncertainty band (default: when the model is an RVR model).
    level, n_samples
        Band probability and posterior samples (see :meth:`shipid.model.ship_model.ShipModel.simulate`).
    plot : path, optional
        Write the comparison figure (PNG) there.

    Returns
    -------
    result : dict
        ``{"file", "mse": {"u","v","r","psi"}, "rmse": {...}, "metrics", "measured"}`` in SI
        units at the record's own scale; ``"metrics"`` are the maneuver metrics of the predicted
        motion and ``"measured"`` those of the record (as ``shipid metrics --json``), plus
        ``"extrapolation"`` (the warning text or None) and ``"band_coverage"`` (fraction of the
        record's samples of each channel inside the band, or None).
    prediction : Record
    band : UncertaintyBand or None
    """
    from shipid.evaluation.scores import channel_errors

    if uncertainty is None:
        uncertainty = all(e.has_variance for e in model.expansions.values())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ExtrapolationWarning)
        out = model.simulate(record, uncertainty=uncertainty, level=level, n_samples=n_samples)
    for w in caught:
        if not issubclass(w.category, ExtrapolationWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    extrapolation = next((str(w.message) for w in caught if issubclass(w.category, ExtrapolationWarning)), None)
    prediction, band = out if uncertainty else (out, None)
    errors = channel_errors(record, prediction, channels=ERROR_CHANNELS)
    coverage = None
    if band is not None:
        coverage = {c: float(np.mean(band.covers(c, record.t, getattr(record, c)))) for c in ERROR_CHANNELS}
    result = {
        "file": record.label,
        "mse": {c: float(errors["mse"][c]) for c in ERROR_CHANNELS},
        "rmse": {c: float(errors["rmse"][c]) for c in ERROR_CHANNELS},
        "metrics": _metrics(prediction),
        "measured": _metrics(record),
        "extrapolation": extrapolation,
        "band_coverage": coverage,
    }
    if plot is not None:
        plot_comparison(record, prediction, band, path=plot)
    return result, prediction, band


def evaluate(model, records, *, plot_dir: str | Path | None = None, **options) -> list[dict]:
    """:func:`evaluate_record` for every record; figures ``<plot_dir>/<n>_<name>.png``."""
    results = []
    for k, record in enumerate(records):
        plot = None
        if plot_dir is not None:
            Path(plot_dir).mkdir(parents=True, exist_ok=True)
            plot = Path(plot_dir) / figure_name(k, record.label)
        result, _, _ = evaluate_record(model, record, plot=plot, **options)
        if plot is not None:
            result["figure"] = str(plot)
        results.append(result)
    return results


def figure_name(k: int, label: str) -> str:
    """The name of :func:`evaluate`'s figure of its ``k``-th record (label ``label``), known before
    the work so that a command can check it (``shipid_common.files.check_output_folder``)."""
    return f"{k:02d}_{_slug(label)}.png"


def _slug(text: str) -> str:
    stem = Path(text).stem or text
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in stem)[:60]


def plot_comparison(measured: Record, predicted: Record, band=None, *, path=None, title=None):
    """Measured vs predicted u, v, r, psi, delta and the x-y track, with the band if given.

    Returns the matplotlib figure (Agg backend); writes it to ``path`` when given.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from shipid.evaluation.plotting import save_png

    fig, axes = plt.subplots(3, 2, figsize=(11, 9))
    panels = [("u", "u [m/s]", 1.0), ("v", "v [m/s]", 1.0), ("r", "r [deg/s]", 180 / math.pi),
              ("psi", "psi [deg]", 180 / math.pi), ("delta", "delta [deg]", 180 / math.pi)]
    for ax, (name, label, factor) in zip(axes.flat, panels):
        ax.plot(measured.t, getattr(measured, name) * factor, "k-", lw=1.0, label="measured")
        ax.plot(predicted.t, getattr(predicted, name) * factor, "C1--", lw=1.2, label="predicted")
        if band is not None and name != "delta":
            lo, hi = band.channel(name)
            ax.fill_between(band.t, lo * factor, hi * factor, color="C1", alpha=0.25,
                            label=f"{band.level:.0%} band")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    ax = axes.flat[5]
    ax.plot(measured.y, measured.x, "k-", lw=1.0, label="measured")
    ax.plot(predicted.y, predicted.x, "C1--", lw=1.2, label="predicted")
    ax.set_xlabel("y (east) [m]")
    ax.set_ylabel("x (north) [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    fig.suptitle(title or f"{measured.meta.ship} {measured.meta.maneuver}: {measured.label}")
    fig.tight_layout()
    if path is not None:
        save_png(fig, path)
    return fig


def summary_table(results: list[dict]) -> str:
    """A markdown table of RMSE per channel and the main metrics, one row per record."""
    head = ("| record | RMSE u [m/s] | RMSE v [m/s] | RMSE r [deg/s] | RMSE psi [deg] | "
            "overshoots pred / meas [deg] | advance pred / meas [L] | tactical D pred / meas [L] |")
    lines = [head, "|" + "---|" * 8]
    for res in results:
        rm = res["rmse"]
        p, m = res["metrics"], res["measured"]

        def pair(key, fmt="{:.2f}"):
            a, b = p.get(key), m.get(key)
            if a is None and b is None:
                return "-"
            if isinstance(a, list) or isinstance(b, list):
                fa = "/".join(fmt.format(x) for x in (a or [])[:2]) or "-"
                fb = "/".join(fmt.format(x) for x in (b or [])[:2]) or "-"
                return f"{fa} vs {fb}"
            return f"{'-' if a is None else fmt.format(a)} vs {'-' if b is None else fmt.format(b)}"

        lines.append(
            f"| {Path(res['file']).name} | {rm['u']:.4g} | {rm['v']:.4g} | {math.degrees(rm['r']):.4g} | "
            f"{math.degrees(rm['psi']):.3g} | {pair('overshoots_deg', '{:.1f}')} | {pair('advance_L')} | "
            f"{pair('tactical_diameter_L')} |"
        )
    return "\n".join(lines)
