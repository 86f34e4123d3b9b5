"""A pneumatic network's numbers as C, generated from :mod:`pneumaroll.network` by tracing.

A native pneumatic FMU needs, for the parameters a host sets, what a
:class:`~pneumaroll.network.PneumaticNetwork` hands its compiled kernel: the constants of the
sub-step kernel and of the derivatives kernel (:func:`pneumaroll.kernel_c.constant_values`),
and the static state to start from (:meth:`~pneumaroll.network.PneumaticNetwork.
initial_state`).  This module builds the network once on traced parameters
(:mod:`pneumaroll.tracing`) and writes the C that computes the same numbers; the parameter
checks (each value's rule, :meth:`~pneumaroll.parameters.PneumaticParams._check_consistency`,
:func:`~pneumaroll.network.check_parameters`) are its guards, and so are the structural
choices that select the network's plan (a valve lag, the heat model, radial compliance): a
parameter set that needs another plan than the traced one is refused, naming why.  Which plan a
parameter set selects is traced on its own (:func:`trace_plan_choice`), so that a native model
can carry one traced network per plan and pick the one the parameters choose.

The numbers, in order: the sub-step constants, the derivatives constants, the static state,
the outputs constants, per airspring the values its area and volume laws take (design
volume, design area, half the area gradient, the area gradient: the stroke check), each
valve's dead band (its events), per state the inverse of the scale its error is measured
against with error-controlled sub-steps (:func:`pneumaroll.stepper._error_scales`), and each
delayed hose's delay (the packets in transit).  The total air mass of the error scales is
``math.fsum``'s (the C defines the kernel's correctly rounded sum for it).
"""
from __future__ import annotations

from dataclasses import dataclass

from . import airspring, end_stops, hose, junction, kernel_constants, network, orifice
from . import parameters as parameters_module, stepper, valve
from .kernel_c import fsum_c, substep_constants
from .parameters import PneumaticParams
from .traced_parameters import traced_parameter_set
from .tracing import FSUM_C_NAME, Trace, c_function, tracing

TRACED_MODULES = (network, parameters_module, airspring, hose, valve, orifice, end_stops,
                  kernel_constants, junction, stepper)
"""The modules whose ``math`` and ``np`` the trace replaces (where the network is computed)."""


@dataclass
class NetworkTrace:
    """One network traced: its trace, the plan it compiled to, and the numbers (module
    docstring) with the count of each part."""

    trace: Trace
    plan: object
    numbers: list
    n_substep: int
    n_derivatives: int
    n_state: int
    n_outputs: int
    n_checks: int = 0
    """The first guards: the parameters' own checks (each value's rule, the cross-checks of
    :meth:`~pneumaroll.parameters.PneumaticParams._check_consistency`), the same for every
    plan; the network's guards follow."""


def _evaluated(plan, K, kernel):
    """The C kernel's constants (:func:`~pneumaroll.kernel_c.substep_constants`) from the
    traced mapping ``K``: each expression evaluated on the traced numbers."""
    _, expressions = substep_constants(plan, kernel)
    return [eval(e, {"__builtins__": {}}, {"K": K}) for e in expressions]  # noqa: S307


def trace_network(layout, params=None):
    """Trace the network of ``layout`` for ``params`` (default: the layout's)."""
    params = params if params is not None else PneumaticParams.for_layout(layout)
    trace = Trace()
    with tracing(*TRACED_MODULES):
        p = traced_parameter_set(trace, params, "pneumatics", trace_booleans=False)
        p._check_consistency()
        n_checks = len(trace.guards)
        net = network.PneumaticNetwork(layout, p)
        K = net.kernel_constants()
        substep = _evaluated(net.plan, K, "substep")
        derivatives = _evaluated(net.plan, K, "derivatives")
        outputs = _evaluated(net.plan, K, "outputs")
        y0 = net.initial_state()
        springs = [value for i in range(4) for value in SPRING_LAW_VALUES(K, i)]
        dead_bands = [K[f"dead_band{v.index}"] for v in net.plan.valves]
        inverse_scales = stepper._error_scales(net, y0)
        delays = [net.delays[k] for k in net.delayed_hoses]
    return NetworkTrace(trace, net.plan,
                        substep + derivatives + list(y0) + outputs + springs + dead_bands
                        + inverse_scales + delays,
                        len(substep), len(derivatives), len(y0), len(outputs), n_checks)


def trace_plan_choice(layout, params):
    """The plan choice of ``params`` (:func:`pneumaroll.network.plan_choices`) traced: its
    trace holds only the choice's guards, so that its C function
    (:func:`~pneumaroll.tracing.c_function` with no outputs) returns 0 exactly for the
    parameter sets that choose the same plan."""
    trace = Trace()
    with tracing(*TRACED_MODULES):
        p = traced_parameter_set(trace, params, "pneumatics", trace_booleans=False)
        first = len(trace.guards)
        network.plan_choices(p, [p.valve_parameter(v, "tau_valve") for v in layout.valves])
    trace.guards = trace.guards[first:]
    return trace


def checks_source(traced, name):
    """``static int <name>(const double *P, double *out)``: 0, or the 1-based parameter check
    of ``traced`` (:attr:`NetworkTrace.n_checks`) that refuses ``P``, its reasons as
    ``<name>_text[]``."""
    checks = Trace()
    checks.nodes, checks.parameters = traced.trace.nodes, traced.trace.parameters
    checks.guards = traced.trace.guards[:traced.n_checks]
    return "\n".join([c_function(checks, name, []), _texts(f"{name}_text", checks.guards)])


def _texts(name, guards):
    reasons = [g.reason for g in guards] or [""]
    quoted = ", ".join('"' + r.replace("\\", "\\\\").replace('"', '\\"') + '"' for r in reasons)
    return f"static const char *const {name}[{len(reasons)}] = {{{quoted}}};"


def SPRING_LAW_VALUES(K, i):
    """What airspring ``i``'s area and volume laws take besides the compression, from the
    kernel constants (as :meth:`~pneumaroll.airspring.Airspring.area` and ``volume`` pass
    them): design volume with the dead volume, design area, half the area gradient, the area
    gradient."""
    return (K[f"spring_volume{i}"], K[f"spring_area{i}"], K[f"half_area_gradient{i}"],
            K[f"area_gradient{i}"])


def c_source(layout, params=None, name="network_numbers", traced=None):
    """The C of the network's numbers: ``static int <name>(const double *P, double *out)``
    (0, or the 1-based guard that refuses ``P``), the guards' reasons as
    ``<name>_guard_text[]`` and the counts as an enum (``traced``: the trace of
    :func:`trace_network`, made here when not given).  The correctly rounded sum a traced
    ``math.fsum`` calls comes first, once in a file however many numbers it holds."""
    traced = traced or trace_network(layout, params)
    sums = []
    if any(op[0] == "fsum" for op in traced.trace.nodes):
        sums = ["#ifndef PR_TRACE_FSUM_DEFINED", "#define PR_TRACE_FSUM_DEFINED",
                fsum_c(FSUM_C_NAME), "#endif"]
    return "\n".join(sums + [
        f"enum {{ {name.upper()}_SUBSTEP = {traced.n_substep}, "
        f"{name.upper()}_DERIVATIVES = {traced.n_derivatives}, "
        f"{name.upper()}_STATE = {traced.n_state}, "
        f"{name.upper()}_OUTPUTS = {traced.n_outputs}, "
        f"{name.upper()}_COUNT = {len(traced.numbers)}, "
        f"{name.upper()}_PARAMETERS = {len(traced.trace.parameters)} }};",
        c_function(traced.trace, name, traced.numbers),
        _texts(f"{name}_guard_text", traced.trace.guards), ""])
