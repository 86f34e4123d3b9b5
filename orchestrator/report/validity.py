"""States the model cannot represent, found in a run's recorded outputs.

The physics has assumed end stops, a small-angle roll plane and an ideal gas in a spring of any
size, so a hard manoeuvre "finishes" in states that depend on assumptions or that a truck never
reaches.  Each check below compares a recorded
output with the limit of the model's validity and reports where, when and how far it was
exceeded.  The checks read ``result.csv``'s columns, and, when the run kept them, the states at
the steps where each checked output was lowest and highest (``metadata["step_extremes"]``,
:mod:`.extremes`): merged into the samples by time, they make a limit crossed between two
recorded samples count too, with its worst value.

Checks (a registry: name -> function of the run's columns and parameters):

``stroke``
    Drive-axle airspring compression ``x`` beyond ``pneumatics.stroke_jounce`` (jounce, into the
    bump stop) or below ``-pneumatics.stroke_rebound`` (rebound, into the rebound limit): the
    stops' force laws are assumed.
``lift_off``
    Tire normal load ``F_tire`` zero (or, in a result of a model without lift-off, below
    zero): a wheel off the ground.  The tires are unilateral, so this is modelled; it is
    reported because the roll plane has no lateral tire forces and no wheel lift-off is what
    the paper's results assume.
``pressure_vacuum``
    Airspring absolute pressure below the atmospheric pressure: the bellows would collapse.
``pressure_over_tank``
    Airspring pressure above the supply tank pressure: beyond what the leveling system ever
    supplies, the spring compressed far past its design range.
``volume``
    Airspring volume ``V0 - A0 (x + k x^2 / 2)`` or effective area ``A0 (1 + k x)`` not
    positive (the formula leaves its domain).
"""
from __future__ import annotations

import numpy as np

from pneumaroll.airspring import AIRSPRING_AREA_LAW, AIRSPRING_VOLUME_LAW
from pneumaroll.layout import CORNERS
from pneumaroll.truck import ALL_CORNERS
from pneumaroll.units import INCH, LBF, PSI


def _num(value):
    """Four significant digits without an exponent for everyday magnitudes."""
    text = f"{value:.4g}"
    return f"{value:.0f}" if "e+" in text else text


def _episode(what, where, t, excess, value, limit, unit, scale):
    """One warning from a boolean mask ``excess`` over the samples ``t`` (``None`` if empty)."""
    idx = np.nonzero(excess)[0]
    if not len(idx):
        return None
    worst = idx[np.argmax(np.abs(value[idx] - limit))]
    shown, lim = value[worst] / scale, limit / scale
    message = (f"{where}: {what} from {t[idx[0]]:.2f} s to {t[idx[-1]]:.2f} s, worst "
               f"{_num(shown)} {unit} at {t[worst]:.2f} s (limit {_num(lim)} {unit}, "
               f"{_num(abs(shown - lim))} {unit} beyond)")
    return {"what": what, "where": where, "from_s": float(t[idx[0]]), "to_s": float(t[idx[-1]]),
            "worst_at_s": float(t[worst]), "worst": float(shown), "limit": float(lim),
            "unit": unit, "message": message}


def _stroke(t, col, pneu, truck):
    out = []
    for c in CORNERS:
        x = col(f"truck.x_{c}")
        if x is None:
            continue
        out.append(_episode("airspring stroke exceeded (jounce, past the bump stop)", f"x_{c}",
                            t, x > pneu["stroke_jounce"], x, pneu["stroke_jounce"], "in", INCH))
        out.append(_episode("airspring stroke exceeded (rebound, past full extension)", f"x_{c}",
                            t, x < -pneu["stroke_rebound"], x, -pneu["stroke_rebound"], "in", INCH))
    return out


def _lift_off(t, col, pneu, truck):
    out = []
    for c in ALL_CORNERS:
        F = col(f"truck.F_tire_{c}")
        if F is not None:
            out.append(_episode("wheel off the ground (tire load zero: lift-off, modelled)",
                                f"F_tire_{c}", t, F <= 0.0, F, 0.0, "lbf", LBF))
    return out


def _pressures(t, col, pneu, truck, above):
    out = []
    limit = pneu["tank_pressure_gauge"] + pneu["p_atm"] if above else pneu["p_atm"]
    for c in CORNERS:
        p = col(f"pneumatics.p_{c}")
        if p is None:
            continue
        gauge = p - pneu["p_atm"]
        if above:
            out.append(_episode("airspring pressure above the supply tank pressure", f"p_{c}", t,
                                p > limit, gauge, limit - pneu["p_atm"], "psig", PSI))
        else:
            out.append(_episode("airspring pressure below atmospheric (the bellows would collapse)",
                                f"p_{c}", t, p < limit, gauge, 0.0, "psig", PSI))
    return out


def _volume(t, col, pneu, truck):
    out = []
    A0, k, V0 = pneu["A0"], pneu["k_area"], pneu["V0"]
    for c in CORNERS:
        x = col(f"truck.x_{c}")
        if x is None:
            continue
        V = AIRSPRING_VOLUME_LAW.function(x, V0, A0, 0.5 * k)  # the bag alone, no dead volume
        A = AIRSPRING_AREA_LAW.function(x, A0, k)
        out.append(_episode("airspring volume not positive", f"x_{c}", t, V <= 0.0, V / INCH**3,
                            0.0, "in3", 1.0))
        out.append(_episode("airspring effective area not positive", f"x_{c}", t, A <= 0.0,
                            A / INCH**2, 0.0, "in2", 1.0))
    return out


CHECKS = {
    "stroke": _stroke,
    "lift_off": _lift_off,
    "pressure_vacuum": lambda t, col, pneu, truck: _pressures(t, col, pneu, truck, above=False),
    "pressure_over_tank": lambda t, col, pneu, truck: _pressures(t, col, pneu, truck, above=True),
    "volume": _volume,
}
"""The validity checks by name, each ``check(t, col, pneumatic_params, truck_params)`` ->
list of warnings or ``None``s."""


def validity_warnings(result):
    """The warnings of a vehicle run: a list of dicts with ``what``, ``where``, ``from_s``,
    ``to_s``, ``worst_at_s``, ``worst``, ``limit``, ``unit`` and a one-line ``message``.

    Parameters are taken from ``result.metadata["parameters"]`` (as :func:`.single_run.run` records
    them); a result without them (or without the columns) is checked for what it has."""
    from pneumaroll.parameters import PneumaticParams, TruckParams
    params = result.metadata.get("parameters", {})
    pneu = {**PneumaticParams().as_dict(), **params.get("pneumatics", {})}
    truck = {**TruckParams().as_dict(), **params.get("truck", {})}
    t = np.asarray(result.time, dtype=float)
    extra = result.metadata.get("step_extremes") or {}
    extra_t = np.asarray(extra.get("time", []), dtype=float)
    order = np.argsort(np.concatenate([t, extra_t]), kind="stable")
    t = np.concatenate([t, extra_t])[order]

    def col(name):
        if name not in result:
            return None
        values = np.asarray(result[name], dtype=float)
        more = extra.get(name)
        if more is None or len(more) != len(extra_t):
            more = np.full(len(extra_t), np.nan)  # NaN compares false: no episode from it
        return np.concatenate([values, np.asarray(more, dtype=float)])[order]

    found = []
    for check in CHECKS.values():
        found += [w for w in check(t, col, pneu, truck) if w is not None]
    return sorted(found, key=lambda w: w["from_s"])
