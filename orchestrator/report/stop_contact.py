"""End-stop contact key figures: how long and how hard the drive-axle airsprings sit in their
end stops (docs/model.md 2.1).  The stops are assumed, so a result that leans on them leans on
an assumption; these figures say how much.

time_in_stop_s
    Time during which at least one drive-axle airspring is past its jounce or rebound stroke
    (from the recorded samples: each sample in a stop counts the spacing to the next).
peak_stop_force_lbf
    Largest ``|end-stop force|`` of the four drive-axle springs over the samples: the end-stop
    law (:data:`pneumaroll.end_stops.END_STOP_LAW`) at the recorded compression and compression
    rate, with the run's own stop parameters (damping included).

Both need the run's stop parameters (``metadata["parameters"]["pneumatics"]``) and the
recorded compressions; a run without them has neither.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from pneumaroll.end_stops import END_STOP_LAW, stop_coefficients
from pneumaroll.layout import CORNERS
from pneumaroll.units import LBF

STOP_PARAMETERS = ("stroke_jounce", "stroke_rebound", "bump_stop_rate", "bump_stop_depth",
                   "rebound_stop_rate", "rebound_stop_depth")
"""The pneumatic parameters the figures need (the damping, where absent, is 0: results
written before the stops had damping were undamped)."""
DAMPING_PARAMETERS = ("bump_stop_damping", "rebound_stop_damping")


def figures(result):
    """``{"time_in_stop_s": ..., "peak_stop_force_lbf": ...}`` of a vehicle run, or ``{}``
    when the run lacks the stop parameters or the compressions."""
    params = result.metadata.get("parameters", {}).get("pneumatics", {})
    names = [f"truck.x_{c}" for c in CORNERS]
    if any(name not in params for name in STOP_PARAMETERS) or any(n not in result for n in names):
        return {}
    values = {name: params[name] for name in STOP_PARAMETERS}
    values.update({name: params.get(name, 0.0) for name in DAMPING_PARAMETERS})
    x_jounce, x_rebound, *coefficients = stop_coefficients(SimpleNamespace(**values))
    t = np.asarray(result.time, dtype=float)
    x = np.vstack([np.asarray(result[n], dtype=float) for n in names])
    v = np.vstack([np.asarray(result[f"truck.v_{c}"], dtype=float) if f"truck.v_{c}" in result
                   else np.zeros(len(t)) for c in CORNERS])
    inside = (x > x_jounce) | (x < -x_rebound)
    spacing = np.diff(t, append=t[-1]) if len(t) else t
    peak = 0.0
    for corner, sample in zip(*np.nonzero(inside)):
        force = END_STOP_LAW.function(float(x[corner, sample]), float(v[corner, sample]),
                                      x_jounce, x_rebound, *coefficients)
        peak = max(peak, abs(force))
    return {"time_in_stop_s": float(np.sum(spacing[inside.any(axis=0)])),
            "peak_stop_force_lbf": peak / LBF}
