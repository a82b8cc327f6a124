"""Figures of maneuver records: time series of u, v, r, psi, delta and the x-y trajectory.

Uses matplotlib's Agg backend through :class:`matplotlib.figure.Figure` directly, so it never
needs a display and never touches pyplot's global state.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from shipid_common.files import atomic_write
from shipid.records.record import Record

__all__ = ["plot_record", "save_png", "save_record_plot"]

#: Panels of the time-series column: channel, label, factor from SI.
_SERIES = (
    ("u", "u [m/s]", 1.0),
    ("v", "v [m/s]", 1.0),
    ("r", "r [deg/s]", 180.0 / math.pi),
    ("psi", "psi [deg]", 180.0 / math.pi),
    ("delta", "delta [deg]", 180.0 / math.pi),
)


def plot_record(record: Record, *others: Record, labels=None) -> Figure:
    """A figure of one or more records: five time series and the trajectory.

    Parameters
    ----------
    record : Record
        The first (reference) record.
    *others : Record
        More records drawn on the same axes (e.g. a prediction against a measurement).
    labels : sequence of str, optional
        Legend labels; default the records' labels.

    Returns
    -------
    matplotlib.figure.Figure
        Left column: u, v, r, psi, delta against time (angles in degrees, MMG sign: positive to
        starboard). Right: trajectory, y (east) across, x (north) up, equal axes.
    """
    records = (record, *others)
    labels = list(labels) if labels is not None else [r.label for r in records]
    if len(labels) != len(records):
        raise ValueError(f"labels: {len(labels)} given, expected {len(records)} (one per record)")
    fig = Figure(figsize=(11, 9), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(len(_SERIES), 2, width_ratios=(1.4, 1))
    axes = [fig.add_subplot(grid[k, 0]) for k in range(len(_SERIES))]
    for ax, (channel, label, factor) in zip(axes, _SERIES):
        for rec, name in zip(records, labels):
            ax.plot(rec.t, factor * np.asarray(getattr(rec, channel)), lw=1.0, label=name)
        ax.set_ylabel(label)
        ax.grid(True, lw=0.3)
    for ax in axes[:-1]:
        ax.sharex(axes[-1])
        ax.tick_params(labelbottom=False)
    axes[-1].set_xlabel("t [s]")
    track = fig.add_subplot(grid[:, 1])
    for rec, name in zip(records, labels):
        track.plot(rec.y, rec.x, lw=1.0, label=name)
        track.plot(rec.y[:1], rec.x[:1], "o", ms=4, color=track.lines[-1].get_color())
    track.set_xlabel("y (east) [m]")
    track.set_ylabel("x (north) [m]")
    track.set_aspect("equal", adjustable="datalim")
    track.grid(True, lw=0.3)
    track.legend(loc="best", fontsize="small")
    fig.suptitle(f"{record.meta.ship} {record.meta.maneuver} (scale 1:{record.meta.scale:g})")
    return fig


def save_record_plot(record: Record, path: str | Path, *others: Record, labels=None, dpi: int = 100) -> Path:
    """Write :func:`plot_record` as a PNG; returns the path."""
    path = Path(path)
    return save_png(plot_record(record, *others, labels=labels), path, dpi=dpi)


def save_png(fig, path, dpi: int = 110) -> Path:
    """Write ``fig`` as a PNG through :func:`shipid_common.files.atomic_write` (the old file stays
    whole if the write fails); a figure made by pyplot is closed afterwards, written or not, so
    that pyplot's registry does not keep it. Returns the path."""
    path = Path(path)
    try:
        with atomic_write(path, "wb") as fh:
            fig.savefig(fh, dpi=dpi, format="png")
    finally:
        if getattr(fig.canvas, "manager", None) is not None:  # a pyplot figure
            import matplotlib.pyplot as plt

            plt.close(fig)
    return path
