"""The parameter checks of a pneumatic network's sub-stepping as C, for a native model.

Why: a native pneumatic model (``fmus/native/network_model.c``) steps with fixed sub-steps
(``substep_tolerance`` 0) or with error-controlled ones (``> 0``), as
:class:`~pneumaroll.stepper.PneumaticStepper` does, whichever the host sets.  Its numbers
(:mod:`pneumaroll.network_c`) are traced with fixed sub-steps, and none of them depends on the
tolerance (:func:`check_numbers_free_of_tolerance`), but the parameter checks branch on it
(:meth:`~pneumaroll.parameters.PneumaticParams._check_consistency`,
:func:`~pneumaroll.network.check_parameters`): traced at 0, their guards refuse every positive
tolerance.  So the checks are traced once more, for each plan a native model carries, with a
positive tolerance (:data:`CONTROLLED_TOLERANCE`, the smallest the checks allow: every positive
tolerance they accept takes the same branches), and the guards of that trace that read the
tolerance are what a host's positive tolerance must pass, in the checks' own words.  Where the
Python refuses every positive tolerance (a hose with a transport delay, ``transport_delay``
true), the C refuses it with the Python's message.
"""
from __future__ import annotations

from . import network, network_c
from .parameters import SMALLEST_SUBSTEP_TOLERANCE, ParameterError
from .traced_parameters import traced_parameter_set
from .tracing import Trace, _needed, _operand_ids, c_function, tracing

__all__ = ["CONTROLLED_TOLERANCE", "check_numbers_free_of_tolerance", "controlled_checks_c",
           "fixed_substeps", "trace_controlled_checks"]

CONTROLLED_TOLERANCE = SMALLEST_SUBSTEP_TOLERANCE
"""The positive ``substep_tolerance`` the network is traced with for the checks of
error-controlled sub-steps."""


def fixed_substeps(params):
    """``params`` with fixed sub-steps: what the network's numbers are traced with."""
    return params.replace(substep_tolerance=0.0)


def check_numbers_free_of_tolerance(traced):
    """Raise ValueError when a number of the network trace ``traced``
    (:func:`pneumaroll.network_c.trace_network`) depends on ``substep_tolerance``: the native
    model computes them with the tolerance set to 0 and would be wrong."""
    index = traced.trace.parameters.index("substep_tolerance")
    needed = _needed(traced.trace, _operand_ids(traced.numbers))
    if any(traced.trace.nodes[n] == ("param", index) for n in needed):
        raise ValueError("a number of the traced network depends on substep_tolerance: the "
                         "native model computes its numbers at substep_tolerance 0")


def _c_text(text):
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ") + '"'


def _depends_on(trace, guard, index):
    operands = [x for x in (guard.left, guard.right) if isinstance(x, int)]
    return any(trace.nodes[n] == ("param", index) for n in _needed(trace, operands))


def trace_controlled_checks(layout, params):
    """The parameter checks (:meth:`~pneumaroll.parameters.PneumaticParams._check_consistency`,
    :func:`~pneumaroll.network.check_parameters`) traced with a positive tolerance and the
    rest of ``params``: ``(trace, None)`` with the guards that read the tolerance, or
    ``(None, message)`` where the Python refuses every positive tolerance for them."""
    try:
        controlled = params.replace(substep_tolerance=CONTROLLED_TOLERANCE)
        trace = Trace()
        with tracing(*network_c.TRACED_MODULES):
            p = traced_parameter_set(trace, controlled, "pneumatics", trace_booleans=False)
            p._check_consistency()
            network.check_parameters(layout, p)
    except ParameterError as exc:
        return None, str(exc)
    index = trace.parameters.index("substep_tolerance")
    trace.guards = [g for g in trace.guards if _depends_on(trace, g, index)]
    return trace, None


def controlled_checks_c(layout, params, name, parameters=None):
    """The C of ``static const char *<name>(const double *P)``: NULL when the parameters
    ``P`` (in the order of the network trace, which is the parameter set's) with their
    positive ``substep_tolerance`` pass the Python's checks of error-controlled sub-steps for
    the plan of ``params``, else the reason in the checks' words (``parameters``: the names
    of ``P``, checked against the trace's)."""
    trace, refusal = trace_controlled_checks(layout, params)
    if trace is not None and parameters is not None and trace.parameters != list(parameters):
        raise ValueError("the checks' trace reads the parameters in another order than P")
    if trace is None:
        return "\n".join([f"static const char *{name}(const double *P)", "{", "    (void)P;",
                          f"    return {_c_text(refusal)};", "}"])
    reasons = [g.reason for g in trace.guards] or [""]
    return "\n".join([
        c_function(trace, f"{name}_guards", []),
        f"static const char *{name}(const double *P)", "{",
        f"    static const char *const reasons[{len(reasons)}] = "
        f"{{{', '.join(_c_text(r) for r in reasons)}}};",
        f"    const int guard = {name}_guards(P, NULL);",
        "    return guard ? reasons[guard - 1] : NULL;", "}"])
