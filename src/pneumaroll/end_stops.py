"""The airspring's end stops: its internal bump stop (jounce) and the rebound limit.

Both are progressive force laws that act only past the stroke limits
(``pneumatics.stroke_jounce`` / ``stroke_rebound``).  The force grows with the square of the
penetration ``d`` past a limit, ``F = rate d^2 / (2 depth)``: its rate ``rate d / depth`` starts
at zero (the force is continuous with a continuous slope, which keeps the RK4 sub-steps and the
coupling smooth when a stop is reached) and reaches ``rate`` at the penetration ``depth``.  The
jounce stop pushes the body up and the axle down (like the air); the rebound limit (a strap or
the damper's end) pulls them together.  The values are assumed (docs/model.md 2.1): a rate of
0 removes a stop.

Inside a stop its damping adds a force proportional to the penetration times the compression
rate, ``damping (d / depth) v``: the Hunt-Crossley form of an impact law (Hunt and Crossley
1975, J. Appl. Mech. 42), zero at first contact, so the force stays continuous when a stop is
met however fast; the damping is ``damping`` at the penetration ``depth``, as the rate is
``rate`` there.  A stop pushes or pulls, never the other way: a bumper leaving fast does not
hold the axle back.  Damping 0, the default, is the undamped law exactly.

The force is part of the spring: the pneumatic model adds it to the air force in its force
output, so the coupling interface is unchanged.
"""
from __future__ import annotations

from .inline import Law

END_STOP_LAW = Law("end_stop_force", ("x", "v", "x_jounce", "x_rebound", "c_jounce", "c_rebound",
                                        "b_jounce", "b_rebound"), ("F",), """
    F = 0.0
    if x > x_jounce:
        F = 0.5 * c_jounce * (x - x_jounce) * (x - x_jounce)
        if b_jounce > 0.0:
            F = max(F + b_jounce * (x - x_jounce) * v, 0.0)
    elif x < -x_rebound:
        F = -0.5 * c_rebound * (x + x_rebound) * (x + x_rebound)
        if b_rebound > 0.0:
            F = min(F - b_rebound * (x + x_rebound) * v, 0.0)
    """, doc="""End-stop force at compression ``x`` and compression rate ``v`` [N], positive
    pushing body up and axle down: ``c_jounce d^2 / 2 + b_jounce d v`` at a penetration ``d =
    x - x_jounce`` past the jounce limit (never pulling), ``-c_rebound d^2 / 2 + b_rebound d v``
    at ``d = -x_rebound - x`` past the rebound limit (never pushing), zero between: the damping
    opposes the motion deeper into a stop and eases the way out;
    ``c = rate / depth`` [N/m2], ``b = damping / depth`` [N s/m2].""")
"""The end-stop law written once (the pneumatic kernels inline it into their force output)."""


def stop_coefficients(params):
    """``(x_jounce, x_rebound, c_jounce, c_rebound, b_jounce, b_rebound)`` of a
    :class:`~pneumaroll.parameters.PneumaticParams`: the limits [m], the progression
    ``rate / depth`` [N/m2] and the damping progression ``damping / depth`` [N s/m2] of each
    stop."""
    return (params.stroke_jounce, params.stroke_rebound,
            params.bump_stop_rate / params.bump_stop_depth,
            params.rebound_stop_rate / params.rebound_stop_depth,
            params.bump_stop_damping / params.bump_stop_depth,
            params.rebound_stop_damping / params.rebound_stop_depth)


def end_stop_force(x, params, v=0.0):
    """The end-stop force [N] at compression ``x`` and compression rate ``v`` for a parameter
    set (:data:`END_STOP_LAW`)."""
    x_jounce, x_rebound, *coefficients = stop_coefficients(params)
    return END_STOP_LAW.function(x, v, x_jounce, x_rebound, *coefficients)
