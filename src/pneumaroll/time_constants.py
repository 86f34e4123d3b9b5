"""The pneumatic network's fastest time constant, from which the masters choose the RK4 sub-step.

An explicit RK4 sub-step ``h`` is stable for a decaying mode of time constant ``tau`` while
``h / tau < 2.785``; beyond, a round-off disturbance at rest grows until the nonlinear hose
law stops it and leaves a spurious equilibrium.  The fastest mode is the laminar flow between
two airsprings through their hose at rest (about 1.6 ms for two springs of one side of the
balanced layout through 1.5 m + 1.5 m of 10.16 mm hose; tens of ms for OE's thin hoses), or,
with the airsprings' heat model and a very large heat transfer coefficient, the air's thermal
time constant.  It is found as the largest eigenvalue of the network's Jacobian at its static
state (air masses, and temperatures with the heat model; compressions at design height, valves
in their dead band), by central differences of
the generated rates: so it holds for any layout and parameter set.  The stepper computes it
once, when it is built (:class:`~pneumaroll.stepper.PneumaticStepper`), and never takes a
longer sub-step, whatever ``max_substep`` allows.
"""
from __future__ import annotations

import numpy as np

RK4_STABILITY = 2.785
"""``h |lambda|`` at which classical RK4 stops being stable on the negative real axis."""
SUBSTEP_PER_TIME_CONSTANT = 2.0
"""The sub-step the masters choose, in fastest time constants: inside RK4's stability limit
with a margin (the mode is damped by a factor 3 per sub-step there)."""
JACOBIAN_PERTURBATION = 1e-7
"""The central differences' step, relative to each state's static value."""


def jacobian_states(plan):
    """The state indices of the Jacobian whose fastest mode caps the sub-step: the air masses
    of the capacitive nodes, and the airsprings' temperatures with the heat model on."""
    states = list(range(plan.n_cap))
    if plan.has_heat:
        states += list(range(plan.i_heat, plan.i_heat + 4))
    return states


def fastest_time_constant(network):
    """The shortest time constant [s] of the network's air masses at rest, and of the
    airsprings' temperatures with the heat model on (``inf`` when nothing moves, as in a
    layout of closed springs without the heat model)."""
    y0 = network.initial_state()
    states = jacobian_states(network.plan)
    n = len(states)
    x = [0.0] * 4
    dy = [0.0] * network.n_state
    J = np.zeros((n, n))
    for col, j in enumerate(states):
        h = JACOBIAN_PERTURBATION * y0[j]
        cols = []
        for sign in (1.0, -1.0):
            y = list(y0)
            y[j] += sign * h
            network.rates(y, x, dy, None, None)
            cols.append(np.array([dy[i] for i in states]))
        J[:, col] = (cols[0] - cols[1]) / (2 * h)
    rate = float(np.max(np.abs(np.linalg.eigvals(J)))) if n else 0.0
    return float("inf") if rate == 0.0 else 1.0 / rate


SHORTEST_CAPPED_SUBSTEP = 1e-4
"""A stable sub-step shorter than this [s] is not imposed: a network that stiff (a 0.5 m hose,
a 0.1 L spring) would need tens of thousands of sub-steps per communication step, so it keeps
``max_substep`` and an unstable step is refused by a named discard, as for any parameter set
outside the explicit integration's reach (docs/model.md 2.4)."""


def stable_substep(network):
    """The largest RK4 sub-step [s] the stepper takes for this network:
    :data:`SUBSTEP_PER_TIME_CONSTANT` fastest time constants."""
    return SUBSTEP_PER_TIME_CONSTANT * fastest_time_constant(network)
