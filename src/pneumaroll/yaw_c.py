"""The yaw plane's numbers as C, generated from :mod:`pneumaroll.yaw_plane` by tracing.

A native yaw-plane FMU needs, per step, what :class:`~pneumaroll.yaw_plane.YawPlaneModel`
computes from the parameters and the step's speed and held cornering stiffnesses: the matrices
``A``, ``B`` of ``x' = A x + B delta`` (:meth:`~pneumaroll.yaw_plane.YawPlaneModel.matrices`),
the slip rows ``S`` (:meth:`~pneumaroll.yaw_plane.YawPlaneModel.slip_rows`) and the motion
outputs (:func:`pneumaroll.yaw_stepper.motion_outputs`).  This module runs that Python code
once on traced numbers (:mod:`pneumaroll.tracing`): the parameters, and the speed, the
stiffnesses and the state as further traced arguments.  The expressions become straight-line
C of all of them (``P`` holds the parameters, then the speed, the stiffnesses, the state); the
parameter checks of :class:`~pneumaroll.yaw_parameters.YawPlaneParams` and the model's own
(the tractor's own yaw inertia) are the guards, evaluated once at initialisation.  The
stiffnesses themselves follow the loads and the slips through branches, so they are not traced
but translated: :data:`~pneumaroll.yaw_plane.HELD_STIFFNESS_LAW`.

The ``trailer`` parameter chooses the states (the tractor alone has no articulation, no trailer
yaw rate, no trailer axles): each value is traced on its own (a *variant*), and the C picks the
one the parameter names.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import parameters as parameters_module
from . import yaw_plane, yaw_stepper
from .tracing import Trace, TracingError, _needed, c_function, tracing
from .traced_parameters import traced_parameter_set
from .truck_c import _c_strings  # the guards' reasons as a C array, as the truck's
from .yaw_parameters import YawPlaneParams

TIRE_PARAMETERS = {"front": "tires_per_side_front", "middle": "tires_per_side_drive",
                   "rear": "tires_per_side_drive", "trailer1": "tires_per_side_trailer",
                   "trailer2": "tires_per_side_trailer"}
"""Each axle's tires-per-side parameter (as :class:`~pneumaroll.yaw_plane.YawPlaneModel`
reads it)."""
LAW_PARAMETERS = ("cornering_coefficient", "cornering_peak_load", "friction")
"""The held stiffness law's parameters after the tires per side, in its order."""


@dataclass
class YawTrace:
    """One variant traced: its sizes, the traced outputs of each generated function and where
    the per-step arguments sit in ``P``."""

    trace: Trace
    n_parameters: int
    n_state: int
    n_motion: int
    axles: tuple
    matrices: list   # A row by row, then B
    slips: list      # S row by row
    motion: list     # the seven motion outputs


def _step_arguments(trace, model):
    """The speed, the stiffnesses and the state as traced arguments (values for the trace
    only: the code traced does not branch on them, which :func:`trace_yaw` checks)."""
    speed = trace.parameter("speed", 20.0)
    stiffness = [trace.parameter(f"C_{axle}", 2.0e5) for axle in model.axles]
    x = np.array([trace.parameter(f"x_{k}", 1e-3 * (k + 1)) for k in range(model.n_state)],
                 dtype=object)
    return speed, stiffness, x


def _check_guards_on_parameters(trace, n_parameters):
    """Every guard must depend on the parameters alone: a branch on the speed, a stiffness or
    the state would make the straight-line C wrong for other values."""
    for guard in trace.guards:
        roots = [x for x in (guard.left, guard.right) if isinstance(x, int)]
        for node in _needed(trace, roots):
            op = trace.nodes[node]
            if op[0] == "param" and op[1] >= n_parameters:
                raise TracingError(f"the yaw plane branches on {trace.parameters[op[1]]} "
                                   f"({guard.reason}): its C would hold one branch only")


def trace_yaw(params=None, trailer=None):
    """Trace the yaw plane for ``params`` (default: the table's) with ``trailer`` (default:
    the set's own)."""
    params = params if params is not None else YawPlaneParams()
    if trailer is not None:
        params = params.replace(trailer=trailer)
    trace = Trace()
    with tracing(yaw_plane, yaw_stepper, parameters_module):
        p = traced_parameter_set(trace, params, "yaw", trace_booleans=True)
        p._check_consistency()
        model = yaw_plane.YawPlaneModel(p)
        n_parameters = len(trace.parameters)
        speed, stiffness, x = _step_arguments(trace, model)
        A, B = model.matrices(speed, stiffness)
        S = model.slip_rows(speed)
        motion = yaw_stepper.motion_outputs(model, x, speed)
    _check_guards_on_parameters(trace, n_parameters)
    return YawTrace(trace, n_parameters, model.n_state, model.n_motion, tuple(model.axles),
                    list(A.ravel()) + list(B), list(S.ravel()), list(motion))


def variants(params=None):
    """The variants in the C's order: without trailer (0), with (1)."""
    return [trace_yaw(params, trailer) for trailer in (False, True)]


def _variant_c(v, t):
    """The C functions and the table row of variant ``v``."""
    parts = [c_function(t.trace, f"yaw_guards_{v}", [0.0]),  # one dummy: out is used
             c_function(t.trace, f"yaw_matrices_{v}", t.matrices, guards=False),
             c_function(t.trace, f"yaw_slips_{v}", t.slips, guards=False),
             c_function(t.trace, f"yaw_motion_{v}", t.motion, guards=False)]
    reasons = [g.reason for g in t.trace.guards] or [""]
    parts.append(f"static const char *const YAW_GUARDS_{v}[{len(reasons)}] = {_c_strings(reasons)};")
    names = t.trace.parameters
    axles = [yaw_plane.AXLES.index(a) for a in t.axles]
    tires = [names.index(TIRE_PARAMETERS[a]) for a in t.axles]
    row = (f"{{{t.n_state}, {t.n_motion}, {len(t.axles)}, {t.n_parameters + 1}, "
           f"{t.n_parameters + 1 + len(t.axles)}, {{{', '.join(map(str, axles))}}}, "
           f"{{{', '.join(map(str, tires))}}}, yaw_guards_{v}, yaw_matrices_{v}, yaw_slips_{v}, "
           f"yaw_motion_{v}, YAW_GUARDS_{v}}}")
    return "\n\n".join(parts), row


def c_source(params=None):
    """The C of the yaw plane's numbers (module docstring): a table ``YAW_VARIANTS`` of the
    variants (sizes, where the stiffnesses and the state sit in ``P``, each axle's wheel
    corners and tires parameter, the generated functions, the guards' reasons), the index of
    ``trailer``, of the law's parameters, and the held stiffness law."""
    from .kernel_c import law_c_function
    traced = variants(params)
    names = traced[0].trace.parameters[:traced[0].n_parameters]
    if any(t.trace.parameters[:t.n_parameters] != names for t in traced):
        raise ValueError("the yaw plane's variants trace different parameters")
    n_max = max(t.n_state for t in traced)
    extended = max(len(t.trace.parameters) for t in traced)
    parts = ["/* Generated by pneumaroll.yaw_c from pneumaroll.yaw_plane: do not edit. */",
             "#include <math.h>", "#include <stddef.h>", "",
             f"enum {{ YAW_PARAMETERS = {len(names)}, YAW_MAX_STATE = {n_max}, "
             f"YAW_MAX_AXLES = {len(yaw_plane.AXLES)}, YAW_ARGUMENTS = {extended}, "
             f"YAW_TRAILER = {names.index('trailer')} }};",
             "static const int YAW_LAW_PARAMETERS[3] = {"
             + ", ".join(str(names.index(n)) for n in LAW_PARAMETERS) + "};", "",
             "typedef struct {",
             "    int n, n_motion, n_axles;   /* states, motion states, axles */",
             "    int stiffness_at, state_at; /* where the stiffnesses and the state sit in P */",
             "    int axle[YAW_MAX_AXLES];    /* each axle's index in the five (its loads' pair) */",
             "    int tires[YAW_MAX_AXLES];   /* each axle's tires-per-side parameter in P */",
             "    int (*guards)(const double *P, double *out);",
             "    int (*matrices)(const double *P, double *out); /* A (n x n), then B (n) */",
             "    int (*slips)(const double *P, double *out);    /* S (axles x n) */",
             "    int (*motion)(const double *P, double *out);   /* the seven motion outputs */",
             "    const char *const *reasons;",
             "} YawVariant;", ""]
    rows = []
    for v, t in enumerate(traced):
        text, row = _variant_c(v, t)
        parts += [text, ""]
        rows.append(row)
    parts.append(f"static const YawVariant YAW_VARIANTS[2] = {{\n    {(',' + chr(10) + '    ').join(rows)}\n}};")
    parts.append(law_c_function(yaw_plane.HELD_STIFFNESS_LAW))
    return "\n".join(parts) + "\n"
