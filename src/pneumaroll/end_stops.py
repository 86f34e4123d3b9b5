"""The airspring's end stops: its internal bump stop (jounce) and the rebound limit.

Both are progressive force laws that act only past the stroke limits
(``pneumatics.stroke_jounce`` / ``stroke_rebound``).  The force grows with the square of the
penetration ``d`` past a limit, ``F = rate d^2 / (2 depth)``: its rate ``rate d / depth`` starts
at zero (the force is continuous with a continuous slope, which keeps the RK4 sub-steps and the
coupling smooth when a stop is reached) and reaches ``rate`` at the penetration ``depth``.  The
jounce stop pushes the body up and the axle down (like the air); the rebound limit (a strap or
the damper's end) pulls them together.  The values are assumed (docs/model.md 2.1): a rate of
0 removes a stop.

The force is part of the spring: the pneumatic model adds it to the air force in its force
output, so the coupling interface is unchanged.
"""
from __future__ import annotations

from .inline import Law

END_STOP_LAW = Law("end_stop_force", ("x", "x_jounce", "x_rebound", "c_jounce", "c_rebound"),
                   ("F",), """
    F = 0.0
    if x > x_jounce:
        F = 0.5 * c_jounce * (x - x_jounce) * (x - x_jounce)
    elif x < -x_rebound:
        F = -0.5 * c_rebound * (x + x_rebound) * (x + x_rebound)
    """, doc="""End-stop force at compression ``x`` [N], positive pushing body up and axle
    down: ``c_jounce (x - x_jounce)^2 / 2`` past the jounce limit, ``-c_rebound (x +
    x_rebound)^2 / 2`` past the rebound limit, zero between; ``c = rate / depth`` [N/m2].""")
"""The end-stop law written once (the pneumatic kernels inline it into their force output)."""


def stop_coefficients(params):
    """``(x_jounce, x_rebound, c_jounce, c_rebound)`` of a
    :class:`~pneumaroll.parameters.PneumaticParams`: the limits [m] and the progression
    ``rate / depth`` [N/m2] of each stop."""
    return (params.stroke_jounce, params.stroke_rebound,
            params.bump_stop_rate / params.bump_stop_depth,
            params.rebound_stop_rate / params.rebound_stop_depth)


def end_stop_force(x, params):
    """The end-stop force [N] at compression ``x`` for a parameter set (:data:`END_STOP_LAW`)."""
    return END_STOP_LAW.function(x, *stop_coefficients(params))
