"""The truck's numbers as C, generated from :mod:`pneumaroll.truck` by tracing.

A native truck FMU needs, for the parameters a host sets, what :class:`~pneumaroll.truck.
TruckModel` computes: the ground-contact matrices ``A``, ``B``, the output matrix over
``w = [s, u, 1]`` and, per wheel, what its lift-off changes (:func:`~pneumaroll.truck.
mode_matrices`, :func:`~pneumaroll.truck.mode_output_matrix`).  This module runs that Python
code once on traced parameters (:mod:`pneumaroll.tracing`) and writes the C that computes the
same numbers, with the parameter checks of :class:`~pneumaroll.parameters.TruckParams` as its
guards; nothing of the truck is written in C by hand.

The boolean parameters choose between formulas (``body_fixed``, ``roll_inertia_about_cg``):
each combination is traced on its own (a *variant*), and the C picks the variant the
parameters name, so every value a host may set has its generated path.

The layout of the numbers (``TruckTables``): ``A`` (n x n), ``B`` (n x m), ``C`` (outputs x
(n + m + 1)), then each wheel's *assignments*: ``(which, row, col)`` positions
(:data:`WHICH`) that take the wheel's value while it is airborne.
"""
from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

import numpy as np

from . import contact_model
from . import parameters as parameters_module
from . import truck as truck_module
from .parameters import TruckParams
from .traced_parameters import traced_parameter_set
from .tracing import Trace, Traced, c_function, tracing

WHICH = ("A", "B", "c", "C")
"""The matrices an airborne wheel changes, by the code the generated table gives them."""

def boolean_parameters():
    """The truck's boolean parameters, in table order: each combination is a variant."""
    return [f.name for f in dataclasses.fields(TruckParams) if isinstance(f.default, bool)]


@dataclass
class TruckTrace:
    """One variant traced: the trace, the numbers (traced or plain) in the table layout and
    the assignment positions of each wheel."""

    trace: Trace
    values: list
    assignments: list  # per wheel: [(which, row, col)]
    booleans: dict


def _checked_parameters(trace, params):
    """The traced truck parameters, their checks and cross-checks guards."""
    p = traced_parameter_set(trace, params, "truck", trace_booleans=True)
    p._check_consistency()
    return p


def _ground_and_modes(model):
    """The ground matrices and each wheel's changes (what differs from them), traced."""
    A, B = model.A, model.B
    C = truck_module.augmented_output_matrix(model)
    n, m = A.shape[0], B.shape[1]
    per_wheel = []
    for i in range(6):
        airborne = tuple(k == i for k in range(6))
        A_i, B_i, c_i = truck_module.mode_matrices(model, airborne)
        C_i = truck_module.mode_output_matrix(model, airborne)
        changes = []
        for which, ground, mode in (("A", A, A_i), ("B", B, B_i), ("c", [0.0] * n, c_i),
                                    ("C", C, C_i)):
            ground, mode = np.asarray(ground, dtype=object), np.asarray(mode, dtype=object)
            if ground.ndim == 1:
                ground, mode = ground[:, None], mode[:, None]
            for row, col in itertools.product(range(mode.shape[0]), range(mode.shape[1])):
                if _differs(ground[row, col], mode[row, col]):
                    changes.append(((which, row, col), mode[row, col]))
        per_wheel.append(changes)
    return (A, B, C), per_wheel, (n, m, C.shape[0])


def _differs(ground, mode):
    """Whether a wheel's lift-off changed an entry: another traced number, or another value."""
    if isinstance(ground, Traced) or isinstance(mode, Traced):
        return ground is not mode
    return float(ground) != float(mode)


def trace_truck(params=None, booleans=None):
    """Trace the truck for ``params`` (default: the paper's) with the boolean parameters
    set to ``booleans`` (``{name: bool}``; default: the set's own)."""
    params = params if params is not None else TruckParams()
    if booleans:
        params = params.replace(**booleans)
    trace = Trace()
    with tracing(truck_module, contact_model, parameters_module):
        p = _checked_parameters(trace, params)
        model = truck_module.TruckModel(p)
        (A, B, C), per_wheel, _ = _ground_and_modes(model)
    values = list(A.ravel()) + list(B.ravel()) + list(C.ravel())
    assignments = []
    for changes in per_wheel:
        assignments.append([position for position, _ in changes])
        values += [value for _, value in changes]
    return TruckTrace(trace, values, assignments,
                      {name: bool(getattr(params, name)) for name in boolean_parameters()})


def variants(params=None):
    """Every boolean combination traced, in the order of the C's variant index (the
    booleans as bits, the first parameter the lowest)."""
    names = boolean_parameters()
    out = []
    for bits in range(2 ** len(names)):
        choice = {name: bool(bits >> k & 1) for k, name in enumerate(names)}
        out.append(trace_truck(params, choice))
    return out


def layout_sizes():
    """``(n, m, outputs)``: the state, input and linear output counts of the tables."""
    return truck_module.N_STATE, truck_module.N_INPUT, truck_module.N_LINEAR_OUTPUTS


def _c_strings(texts):
    return "{" + ", ".join('"' + t.replace("\\", "\\\\").replace('"', '\\"') + '"'
                           for t in texts) + "}"


def _assignment_table(trace_):
    """The C table of each wheel's assignment positions (the same in every variant)."""
    rows, first = [], [0]
    for positions in trace_.assignments:
        rows += [f"{{{WHICH.index(w)}, {r}, {c}}}" for w, r, c in positions]
        first.append(first[-1] + len(positions))
    return rows, first


def c_source(params=None):
    """The C of the truck's numbers (module docstring): ``int truck_numbers(const double *P,
    double *out)`` (0, or the 1-based guard that refuses ``P``; :func:`truck_guard_text`
    says why), the assignment layout and the load transfer ratio law."""
    from .kernel_c import law_c_function
    traced = variants(params)
    rows, first = _assignment_table(traced[0])
    if any(t.assignments != traced[0].assignments for t in traced):
        raise ValueError("the wheels' lift-off changes differ between variants")
    names = boolean_parameters()
    index = {name: traced[0].trace.parameters.index(name) for name in names}
    parts = [f"/* Generated by pneumaroll.truck_c from pneumaroll.truck: do not edit. */",
             "#include <math.h>", "#include <stddef.h>", "",
             f"enum {{ TRUCK_N = {layout_sizes()[0]}, TRUCK_M = {layout_sizes()[1]}, "
             f"TRUCK_OUT = {layout_sizes()[2]}, TRUCK_PARAMETERS = {len(traced[0].trace.parameters)}, "
             f"TRUCK_NUMBERS = {len(traced[0].values)}, TRUCK_ASSIGNMENTS = {len(rows)} }};", "",
             "/* Each wheel's lift-off: {matrix (0 A, 1 B, 2 c, 3 C), row, col}, wheel k's from "
             "TRUCK_WHEEL_FIRST[k]; their values follow the matrices in the numbers. */",
             f"static const int TRUCK_ASSIGNMENT[{len(rows)}][3] = {{{', '.join(rows)}}};",
             f"static const int TRUCK_WHEEL_FIRST[{len(first)}] = {{{', '.join(map(str, first))}}};", ""]
    for v, t in enumerate(traced):
        parts.append(c_function(t.trace, f"truck_numbers_{v}", t.values))
        reasons = [g.reason for g in t.trace.guards]
        parts.append(f"static const char *const TRUCK_GUARDS_{v}[{max(len(reasons), 1)}] = "
                     f"{_c_strings(reasons or [''])};")
        parts.append("")
    select = " | ".join(f"((P[{index[name]}] != 0.0) << {k})" for k, name in enumerate(names)) or "0"
    table = ", ".join(f"truck_numbers_{v}" for v in range(len(traced)))
    guards = ", ".join(f"TRUCK_GUARDS_{v}" for v in range(len(traced)))
    parts.append(f"""\
/* The numbers of the variant the boolean parameters choose; 0, or the 1-based guard that
 * refuses P (its reason: truck_guard_text). */
static int truck_variant(const double *P) {{ return {select}; }}

static int truck_numbers(const double *P, double *out)
{{
    static int (*const variant[])(const double *, double *) = {{{table}}};
    return variant[truck_variant(P)](P, out);
}}

static const char *truck_guard_text(const double *P, int guard)
{{
    static const char *const *const reasons[] = {{{guards}}};
    return reasons[truck_variant(P)][guard - 1];
}}
""")
    parts.append(law_c_function(truck_module.LOAD_TRANSFER_LAW))
    return "\n".join(parts) + "\n"
