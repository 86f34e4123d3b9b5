"""What a master feeds an FMU over one communication step: step means of extrapolated signals.

The truck FMU integrates exactly for inputs held constant over a step (zero-order hold), so the
best constant it can be given is the *mean* of the input over the step.  For the airspring
forces, which are only known at past communication points ``t_k, t_{k-1}, t_{k-2}``, that mean
is the integral of the polynomial through those points over ``[t_k, t_k + H]``:

=====  =========================================  ==============================
order  polynomial                                 step mean
=====  =========================================  ==============================
0      constant ``F_k``                           ``F_k``
1      line through ``F_{k-1}, F_k``              ``(3 F_k - F_{k-1}) / 2``
2      parabola through ``F_{k-2}, F_{k-1}, F_k``  ``(23 F_k - 16 F_{k-1} + 5 F_{k-2}) / 12``
=====  =========================================  ==============================

(the weights of the Adams-Bashforth formulas of orders 1-3).  Until enough history exists the
next lower order is used.  The scenario's own inputs are known functions of time, so their
step mean is taken by a quadrature of matching accuracy: the value at the step's start (order
0), the midpoint rule (order 1), Simpson's rule (order 2).

An FMU that takes input derivatives (``canInterpolateInputs``) is given instead the
polynomial itself: its value at ``t_k`` and its first and second derivatives there
(:func:`polynomial_derivatives`; for the scenario's inputs :func:`input_derivatives`, the
polynomial through the signal at the step's start, middle and end).  A truck that integrates
the polynomial exactly then sees no hold error at all, only the extrapolation's.
"""
from __future__ import annotations

EXTRAPOLATION_ORDERS = (0, 1, 2)
"""Supported orders of the force extrapolation (0 = hold)."""


def force_step_mean(F, F_prev, F_prev2, order):
    """Step mean of the extrapolated forces over the coming step.

    Parameters
    ----------
    F, F_prev, F_prev2 : list of float or None
        The forces at ``t_k``, ``t_{k-1}``, ``t_{k-2}`` (``None`` before the run has them).
    order : {0, 1, 2}
        Extrapolation order; lowered while the history is too short.

    Returns
    -------
    list of float
    """
    if order >= 2 and F_prev2 is not None:
        return [(23.0 * f - 16.0 * f1 + 5.0 * f2) / 12.0 for f, f1, f2 in zip(F, F_prev, F_prev2)]
    if order >= 1 and F_prev is not None:
        return [f + 0.5 * (f - f1) for f, f1 in zip(F, F_prev)]
    return list(F)


def force_step_mean_nonuniform(times, history, H, order):
    """Step mean over ``[t_k, t_k + H]`` of the polynomial through unequally spaced points.

    Parameters
    ----------
    times : tuple of float
        ``(t_k, t_{k-1}, t_{k-2})``, as many as are known (newest first).
    history : tuple of list of float or None
        The forces at those times (newest first; ``None`` where unknown).
    H : float
        The coming step [s].
    order : {0, 1, 2}
        Extrapolation order; lowered while the history is too short.

    Returns
    -------
    list of float
        Equal to :func:`force_step_mean` when the points are spaced by ``H``.
    """
    F, F1, F2 = history
    n = min(order, len(times) - 1)
    if n <= 0 or F1 is None:
        return list(F)
    h1 = times[0] - times[1]
    if n == 1 or F2 is None:
        w = 0.5 * H / h1
        return [f + w * (f - f1) for f, f1 in zip(F, F1)]
    # Newton form about t_k: q(s) = F + d1 s + d2 s (s + h1); its mean over [0, H] is
    # F + d1 H / 2 + d2 (H^2 / 3 + h1 H / 2).
    h2 = times[1] - times[2]
    a = 0.5 * H
    b = (H * H / 3.0 + 0.5 * h1 * H) / (h1 + h2)
    return [f + a * (f - f1) / h1 + b * ((f - f1) / h1 - (f1 - f2) / h2)
            for f, f1, f2 in zip(F, F1, F2)]


def input_step_mean(signal, t, H, order):
    """Step mean over ``[t, t + H]`` of a known input signal, to the accuracy of ``order``."""
    if order == 0:
        return signal(t)
    if order == 1:
        return signal(t + 0.5 * H)
    return (signal(t) + 4.0 * signal(t + 0.5 * H) + signal(t + H)) / 6.0


def polynomial_derivatives(times, history, order):
    """Value and first two derivatives at ``times[0]`` of the extrapolation polynomial.

    Parameters
    ----------
    times : sequence of float
        ``(t_k, t_{k-1}, t_{k-2})``, as many as are known (newest first; any spacing).
    history : tuple of list of float or None
        The signal at those times (newest first; ``None`` where unknown).
    order : {0, 1, 2}
        Polynomial degree; lowered while the history is too short.

    Returns
    -------
    (list, list, list)
        ``q(t_k)``, ``q'(t_k)``, ``q''(t_k)``.  The step mean of ``q`` over ``[t_k, t_k + H]``,
        ``q + q' H / 2 + q'' H^2 / 6``, is :func:`force_step_mean_nonuniform`'s.
    """
    F, F1, F2 = history
    n = min(order, len(times) - 1)
    if n <= 0 or F1 is None:
        zeros = [0.0] * len(F)
        return list(F), zeros, list(zeros)
    h1 = times[0] - times[1]
    if n == 1 or F2 is None:
        return list(F), [(f - f1) / h1 for f, f1 in zip(F, F1)], [0.0] * len(F)
    # Newton form about t_k: q(s) = F + d1 s + d2 s (s + h1): q'(0) = d1 + d2 h1, q''(0) = 2 d2.
    # One pass over the signals (a master calls this every step); the same operations in the
    # same order as the formula, so the same bits.
    h2 = times[1] - times[2]
    h12 = h1 + h2
    first, second = [], []
    for f, f1, f2 in zip(F, F1, F2):
        d1 = (f - f1) / h1
        d2 = (d1 - (f1 - f2) / h2) / h12
        first.append(d1 + d2 * h1)
        second.append(2.0 * d2)
    return list(F), first, second


def input_derivatives(signal, t, H, order):
    """``(value, first, second)`` derivative at ``t`` of the polynomial of degree ``order``
    through a known signal at the step's start, middle (degree 2) and end: what an FMU that
    takes input derivatives is given instead of :func:`input_step_mean` (the same points)."""
    f0 = signal(t)
    if order == 0:
        return f0, 0.0, 0.0
    f1 = signal(t + H)
    if order == 1:
        return f0, (f1 - f0) / H, 0.0
    fm = signal(t + 0.5 * H)
    return f0, (4.0 * fm - 3.0 * f0 - f1) / H, 4.0 * (f0 - 2.0 * fm + f1) / (H * H)
