"""The parameter checks of a pneumatic network's sub-stepping as C, for a native model.

Why: a native pneumatic model (``fmus/native/network_model.c``) steps with fixed sub-steps
(``substep_tolerance`` 0) or with error-controlled ones (``> 0``), as
:class:`~pneumaroll.stepper.PneumaticStepper` does, whichever the host sets.  Its numbers
(:mod:`pneumaroll.network_c`) are traced with fixed sub-steps, and none of them depends on the
tolerance (:func:`check_numbers_free_of_tolerance`), but the parameter checks branch on it
(:meth:`~pneumaroll.parameters.PneumaticParams._check_consistency`,
:func:`~pneumaroll.network.check_parameters`): traced at 0, their guards refuse every positive
tolerance.  So the network is traced once more with a positive tolerance
(:data:`CONTROLLED_TOLERANCE`, the smallest the checks allow: every positive tolerance they
accept takes the same branches), and the guards of that trace are what a host's positive
tolerance must pass, in the checks' own words.  Where the Python refuses every positive
tolerance (a hose with a transport delay), the C refuses it with the Python's message.
"""
from __future__ import annotations

from . import network_c
from .parameters import SMALLEST_SUBSTEP_TOLERANCE, ParameterError
from .tracing import _needed, _operand_ids, c_function

__all__ = ["CONTROLLED_TOLERANCE", "check_numbers_free_of_tolerance", "controlled_checks_c",
           "fixed_substeps"]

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


def _variant_c(layout, params, transport_delay, name, parameters):
    """``name``: the checks of a positive tolerance with ``transport_delay``, as a C function
    of ``P`` returning NULL or the reason."""
    try:
        traced = network_c.trace_network(layout, params.replace(
            substep_tolerance=CONTROLLED_TOLERANCE, transport_delay=transport_delay))
    except ParameterError as exc:  # every positive tolerance refused: the Python's words
        return [f"static const char *{name}(const double *P)", "{",
                f"    (void)P;", f"    return {_c_text(str(exc))};", "}"]
    if traced.trace.parameters != parameters:
        raise ValueError("the controlled trace's parameters are not the network trace's")
    reasons = [g.reason for g in traced.trace.guards] or [""]
    return [c_function(traced.trace, f"{name}_guards", traced.numbers[:1]),
            f"static const char *{name}(const double *P)", "{",
            "    double unused[1];",
            f"    static const char *const reasons[{len(reasons)}] = "
            f"{{{', '.join(_c_text(r) for r in reasons)}}};",
            f"    const int guard = {name}_guards(P, unused);",
            "    return guard ? reasons[guard - 1] : NULL;", "}"]


def controlled_checks_c(layout, params, transport_delays, parameters,
                        name="network_controlled"):
    """The C of ``static const char *<name>(const double *P, int transport_delay)``: NULL
    when the parameters ``P`` (the order ``parameters`` of the network trace), with their
    positive ``substep_tolerance``, pass the Python's checks of error-controlled sub-steps
    for that ``transport_delay``, else the reason.  ``transport_delays``: the values of
    ``transport_delay`` the model takes (one or both)."""
    lines = []
    for value in transport_delays:
        lines += _variant_c(layout, params, value, f"{name}_{int(value)}", parameters)
    lines += [f"static const char *{name}(const double *P, int transport_delay)", "{"]
    lines += [f"    if (transport_delay == {int(value)}) return {name}_{int(value)}(P);"
              for value in transport_delays]
    lines += ['    return "substep_tolerance: no checks for this transport_delay";', "}"]
    return "\n".join(lines)
