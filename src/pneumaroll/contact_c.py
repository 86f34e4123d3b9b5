"""The numbers of a :class:`~pneumaroll.contact_model.ContactModel` as C, by tracing: the
tractor's (:mod:`pneumaroll.truck_c`) and the semitrailer's (:mod:`pneumaroll.semitrailer_c`).

A native FMU of such a model needs, for the parameters a host sets, what the model computes:
the matrices ``A``, ``B`` with every unilateral element engaged, the output matrix over
``w = [s, u, 1]``, the elements' gap rows and, per element, what its disengagement changes
(:meth:`~pneumaroll.contact_model.ContactModel.mode_matrices`, :meth:`~pneumaroll.
contact_model.ContactModel.mode_output_matrix`).  The caller traces the model (its
parameters traced, their checks guards); this module lays the traced numbers out in the
tables the runtime (``fmus/native/lti.c``) reads and writes the C that computes them.

The layout of the numbers: ``A`` (n x n), ``B`` (n x m), ``C`` (rows x (n + m + 1): the
linear outputs, then any gap row that is not one of them), then each element's *changes*:
``(which, row, col)`` positions (:data:`WHICH`).  An entry that one element alone changes
takes the element's value while it is disengaged (a *set*: a tire's rows); an entry that
several change gets each one's change *added* (``which`` ends with ``+``: the two sides of
the fifth wheel's lash act on the same roll row), as :meth:`~pneumaroll.contact_model.
ContactModel.contact_correction` adds them.
"""
from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

import numpy as np

from .tracing import Trace, Traced, c_function

WHICH = ("A", "B", "c", "C")
"""The matrices a disengaged element changes, by the code the generated table gives them (a
set; the code plus :data:`ADDED` for an added change, ``lti.h``'s ``LTI_ADD_*``)."""
ADDED = len(WHICH)


def kind_code(which):
    """The generated table's code of a change position's ``which`` (``"A"``, ``"A+"`` ...)."""
    return WHICH.index(which.rstrip("+")) + (ADDED if which.endswith("+") else 0)


@dataclass
class ContactTrace:
    """One variant traced: the trace, the numbers (traced or plain) in the table layout, each
    element's change positions, its gap's row of ``C`` and the sizes ``(n, m, rows)``."""

    trace: Trace
    values: list
    assignments: list  # per element: [(which, row, col)], which "A".."C" or "A+".."C+"
    contact_rows: list
    sizes: tuple
    booleans: dict


def boolean_parameters(params_class):
    """A parameter class's boolean fields, in table order: each combination is a variant."""
    return [f.name for f in dataclasses.fields(params_class) if isinstance(f.default, bool)]


def differs(ground, mode):
    """Whether an element changed an entry: another traced number, or another value."""
    if isinstance(ground, Traced) or isinstance(mode, Traced):
        return ground is not mode
    return float(ground) != float(mode)


def _objects(matrix):
    matrix = np.asarray(matrix, dtype=object)
    return matrix[:, None] if matrix.ndim == 1 else matrix


def _changes(model, C, off):
    """``{(which, row, col): value}`` of the mode ``off`` where it differs from the ground."""
    A_i, B_i, c_i = model.mode_matrices(off)
    C_i = model.mode_output_matrix(off)
    out = {}
    for which, ground, mode in (("A", model.A, A_i), ("B", model.B, B_i),
                                ("c", [0.0] * model.n_state, c_i), ("C", C, C_i)):
        ground, mode = _objects(ground), _objects(mode)
        for row, col in itertools.product(range(mode.shape[0]), range(mode.shape[1])):
            if differs(ground[row, col], mode[row, col]):
                out[(which, row, col)] = mode[row, col]
    return out


def _increments(model, C, off):
    """What the mode ``off`` adds to each entry: the model's change written on zeros."""
    n, m = model.n_state, model.n_input
    zero = {"A": np.full((n, n), 0.0, dtype=object), "B": np.full((n, m), 0.0, dtype=object),
            "c": np.full(n, 0.0, dtype=object), "C": np.full(C.shape, 0.0, dtype=object)}
    model._disengage(zero["A"], zero["B"], zero["c"], off)
    model._output_rows_off(zero["C"], off)
    zero["c"] = zero["c"][:, None]
    return zero


def _gap_rows(C, G):
    """Each gap's row of ``C`` (a gap that is no output row is appended): ``(C, rows)``."""
    rows, extra = [], []
    for gap in G:
        same = [r for r in range(C.shape[0])
                if not any(differs(C[r, j], gap[j]) for j in range(C.shape[1]))]
        if same:
            rows.append(same[0])
        else:
            rows.append(C.shape[0] + len(extra))
            extra.append(gap)
    return (np.vstack([C] + [np.asarray(extra, dtype=object)]) if extra else C), rows


def contact_tables(model, trace, booleans=None):
    """The :class:`ContactTrace` of a model built on traced parameters of ``trace``."""
    C = np.asarray(model.augmented_output_matrix(), dtype=object)
    C, contact_rows = _gap_rows(C, np.asarray(model.gap_matrix(), dtype=object))
    n, m = model.n_state, model.n_input
    elements = [tuple(k == i for k in range(model.n_contacts)) for i in range(model.n_contacts)]
    changes = [_changes(model, C, off) for off in elements]
    count = {}
    for change in changes:
        for position in change:
            count[position] = count.get(position, 0) + 1
    values = (list(np.asarray(model.A, dtype=object).ravel())
              + list(np.asarray(model.B, dtype=object).ravel()) + list(C.ravel()))
    assignments = []
    for off, change in zip(elements, changes):
        increments = _increments(model, C, off) if any(count[p] > 1 for p in change) else None
        positions = []
        for (which, row, col), value in change.items():
            if count[(which, row, col)] > 1:
                positions.append((which + "+", row, col))
                values.append(increments[which][row, col])
            else:
                positions.append((which, row, col))
                values.append(value)
        assignments.append(positions)
    return ContactTrace(trace, values, assignments, contact_rows, (n, m, C.shape[0]),
                        dict(booleans or {}))


def c_strings(texts):
    """A C array initialiser of string literals."""
    return "{" + ", ".join('"' + t.replace("\\", "\\\\").replace('"', '\\"') + '"'
                           for t in texts) + "}"


def c_source(traced, names, prefix, origin):
    """The C of a model's numbers from its variants ``traced`` (the boolean parameters
    ``names`` as bits, the first the lowest): ``int <prefix>_numbers(const double *P, double
    *out)`` (0, or the 1-based guard that refuses ``P``; ``<prefix>_guard_text`` says why),
    the sizes as ``<PREFIX>_*`` and the change layout ``<PREFIX>_ASSIGNMENT`` (element k's
    from ``<PREFIX>_CONTACT_FIRST[k]``)."""
    first_trace = traced[0]
    if any(t.assignments != first_trace.assignments or t.contact_rows != first_trace.contact_rows
           for t in traced):
        raise ValueError("the elements' changes differ between variants")
    rows, first = [], [0]
    for positions in first_trace.assignments:
        rows += [f"{{{kind_code(w)}, {r}, {c}}}" for w, r, c in positions]
        first.append(first[-1] + len(positions))
    P, p = prefix.upper(), prefix.lower()
    (n, m, out), params = first_trace.sizes, first_trace.trace.parameters
    parts = [f"/* Generated by pneumaroll.contact_c from {origin}: do not edit. */",
             "#include <math.h>", "#include <stddef.h>", "",
             f"enum {{ {P}_N = {n}, {P}_M = {m}, {P}_OUT = {out}, "
             f"{P}_PARAMETERS = {len(params)}, {P}_NUMBERS = {len(first_trace.values)}, "
             f"{P}_ASSIGNMENTS = {len(rows)}, {P}_CONTACTS = {len(first) - 1} }};", "",
             "/* Each element's changes: {kind (0 A, 1 B, 2 c, 3 C set; 4-7 the same added), "
             f"row, col}}, element k's from {P}_CONTACT_FIRST[k]; their values follow the "
             "matrices in the numbers. */",
             f"static const int {P}_ASSIGNMENT[{max(len(rows), 1)}][3] = "
             f"{{{', '.join(rows) or '{0, 0, 0}'}}};",
             f"static const int {P}_CONTACT_FIRST[{len(first)}] = {{{', '.join(map(str, first))}}};",
             f"static const int {P}_CONTACT_ROWS[{max(len(first_trace.contact_rows), 1)}] = "
             f"{{{', '.join(map(str, first_trace.contact_rows)) or '0'}}};", ""]
    for v, t in enumerate(traced):
        parts.append(c_function(t.trace, f"{p}_numbers_{v}", t.values))
        reasons = [g.reason for g in t.trace.guards]
        parts.append(f"static const char *const {P}_GUARDS_{v}[{max(len(reasons), 1)}] = "
                     f"{c_strings(reasons or [''])};")
        parts.append("")
    index = {name: params.index(name) for name in names}
    select = " | ".join(f"((P[{index[name]}] != 0.0) << {k})" for k, name in enumerate(names))
    table = ", ".join(f"{p}_numbers_{v}" for v in range(len(traced)))
    guards = ", ".join(f"{P}_GUARDS_{v}" for v in range(len(traced)))
    parts.append(f"""\
/* The numbers of the variant the boolean parameters choose; 0, or the 1-based guard that
 * refuses P (its reason: {p}_guard_text). */
static int {p}_variant(const double *P) {{ (void)P; return {select or "0"}; }}

static int {p}_numbers(const double *P, double *out)
{{
    static int (*const variant[])(const double *, double *) = {{{table}}};
    return variant[{p}_variant(P)](P, out);
}}

static const char *{p}_guard_text(const double *P, int guard)
{{
    static const char *const *const reasons[] = {{{guards}}};
    return reasons[{p}_variant(P)][guard - 1];
}}
""")
    return "\n".join(parts) + "\n"
