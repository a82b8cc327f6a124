"""What ``shipid simulate`` and ``shipid fmu-maneuver`` print of the maneuver they simulated."""
from __future__ import annotations

import json

#: The metrics of the one-line summary (``--json`` prints every metric).
SUMMARY_METRICS = ("overshoots_deg", "advance_L", "transfer_L", "tactical_diameter_L",
                   "steady_diameter_L")


def print_maneuver(record, as_json: bool) -> None:
    """Print the maneuver metrics of ``record``
    (:func:`shipid.evaluation.metrics.maneuver_metrics`): one JSON object, or one line with the
    maneuver, its samples and span, and :data:`SUMMARY_METRICS`."""
    from shipid.evaluation.metrics import maneuver_metrics

    metrics = maneuver_metrics(record)
    if as_json:
        print(json.dumps(metrics))
        return
    shown = ", ".join(f"{k} {metrics[k]}" for k in SUMMARY_METRICS if metrics.get(k) is not None)
    print(f"{record.meta.maneuver}: {len(record)} samples, {record.t[-1] - record.t[0]:g} s; {shown}")
