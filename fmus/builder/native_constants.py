"""The C runtime's constants, written from the Python values they mirror (``fmus/native``).

Why: the native runtime must take the sub-steps the Python stepper takes, so each number it
shares with the physics has one home, the Python module, and the C reads a header written
from it at build time (``substep_constants.h``, included by ``substep.c``, ``controlled.c``
and ``transit.c``).  Each value is
written as Python's shortest round-trip decimal, which a C compiler reads back as the same
double.
"""
from __future__ import annotations

from pathlib import Path

from pneumaroll import stepper, time_constants

from .atomic import write_new

__all__ = ["SUBSTEP_CONSTANTS", "SUBSTEP_HEADER", "substep_header", "write_substep_header"]

SUBSTEP_HEADER = "substep_constants.h"
"""The header's file name (``substep.c`` includes it by this name)."""

SUBSTEP_CONSTANTS = (
    # C name, the Python module holding the value, its name there
    ("PR_RK4_STABILITY", time_constants, "RK4_STABILITY"),
    ("PR_SUBSTEP_PER_TIME_CONSTANT", time_constants, "SUBSTEP_PER_TIME_CONSTANT"),
    ("PR_JACOBIAN_PERTURBATION", time_constants, "JACOBIAN_PERTURBATION"),
    ("PR_SHORTEST_CAPPED_SUBSTEP", time_constants, "SHORTEST_CAPPED_SUBSTEP"),
    ("PR_SUBSTEP_COUNT_SLACK", stepper, "SUBSTEP_COUNT_SLACK"),
    # the error-controlled sub-steps (controlled.c)
    ("PR_MIN_SUBSTEP", stepper, "MIN_SUBSTEP"),
    ("PR_CONTROL_SAFETY", stepper, "_SAFETY"),
    ("PR_CONTROL_LEAST_FACTOR", stepper, "_LEAST_FACTOR"),
    ("PR_CONTROL_MOST_FACTOR", stepper, "_MOST_FACTOR"),
    ("PR_CONTROL_EXPONENT", stepper, "_CONTROL_EXPONENT"),
    ("PR_DOUBLING_ERROR_DIVISOR", stepper, "_DOUBLING_ERROR_DIVISOR"),
    ("PR_LAST_SUBSTEP_SLACK", stepper, "LAST_SUBSTEP_SLACK"),
    # the packets of a transport delay (transit.c)
    ("PR_ARRIVAL_SLACK", stepper, "ARRIVAL_SLACK"),
)
"""What the runtime reads; the meaning of each is documented where its value lives."""


def _literal(value):
    text = repr(float(value))
    if float(text) != value or not any(c in text for c in ".e"):
        raise ValueError(f"{value!r} has no exact C double literal")  # an inf or a NaN
    return text


def substep_header():
    """The text of :data:`SUBSTEP_HEADER`: one ``#define`` per row of
    :data:`SUBSTEP_CONSTANTS`, each naming its Python home."""
    lines = ["/* Written by pneumaroll.fmus.builder.native_constants from the Python values: "
             "do not edit. */",
             "#ifndef PNEUMAROLL_SUBSTEP_CONSTANTS_H",
             "#define PNEUMAROLL_SUBSTEP_CONSTANTS_H", ""]
    for c_name, module, name in SUBSTEP_CONSTANTS:
        lines.append(f"/* {module.__name__}.{name} */")
        lines.append(f"#define {c_name} {_literal(getattr(module, name))}")
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def write_substep_header(folder):
    """Write :data:`SUBSTEP_HEADER` as a new file in ``folder`` (a build's staging folder,
    never over a file already there) and return its path."""
    path = Path(folder) / SUBSTEP_HEADER
    write_new(path, substep_header())
    return path
