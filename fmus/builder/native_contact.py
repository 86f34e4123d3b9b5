"""The generated half of a native contact-model FMU (the truck, the semitrailer):
``model_generated.h`` for ``native/lti_model.c``.

Such a model is the physics-free runtime (``native/lti.c``, the exact steps of a linear model
with unilateral contacts) over numbers generated from the Python model
(:mod:`pneumaroll.contact_c`).  This module writes the header that ties them to one FMU: its
variables (read from the modelDescription the Python slave's tables produce, so names, value
references and start values are that FMU's), which values are the model's inputs and outputs,
the inputs' domain (refused as the Python stepper refuses them, in its words), the force
offset, the load transfer ratios' sides and the laws they use.  A :class:`ContactFMU` says
what differs between the models.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Callable

from pneumaroll.contact_stepper import MAX_STATE_MAGNITUDE
from pneumaroll.kernel_c import law_c_function
from pneumaroll.truck_stepper import LOAD_TRANSFER_RATES_LAW

from . import native_tables
from .native_tables import (arrays_c, c_double, c_string, fmi3_arrays, scalar_variables,
                            variables_c)

N_FORCES = 4
"""The airspring forces that lead the inputs, absolute in the FMU, ``F - F0`` in the runtime."""


@dataclass(frozen=True)
class ContactFMU:
    """What a contact model's native FMU takes from its Python model."""

    label: str                 # the model's name in messages ("truck")
    inputs: tuple              # per runtime input: (name shown, domain word, limit)
    parameters: Callable       # params -> the traced parameter names, in table order
    numbers_c: Callable        # (params, prefix) -> the C of the numbers (contact_c.c_source)
    interface: Callable        # () -> the FMU's interface (its inputs' derivative orders)
    n_linear_outputs: int
    tire_loads: int            # the first tire load among the linear outputs
    sides: tuple               # per load transfer ratio: (left tires, right tires), indices
    force_offset_c: str        # C expression of F0 from P (parameters) and numbers
    contact_modes: str         # the state's mode refusal ends "... not one of the <this>"


def input_checks_c(fmu):
    """``gen_input_problem``: the first input outside the model's domain, in the words of its
    Python ``check_inputs`` (u: the runtime's inputs, F - F0 first)."""
    lines = ["static int gen_input_problem(const double *u, double F0, char *why, size_t size)",
             "{", "    (void)F0;"]
    for k, (name, bound, limit) in enumerate(fmu.inputs):
        shown = "u[%d] + F0" % k if k < N_FORCES else "u[%d]" % k
        lines += [
            f"    if (!isfinite(u[{k}])) {{ snprintf(why, size, \"{fmu.label} input {name} is not "
            f"finite (%.17g)\", {shown}); return 1; }}",
            f"    if (fabs(u[{k}]) > {c_double(limit)}) {{ snprintf(why, size, \"{fmu.label} "
            f"input {name} = %.17g is outside the model's domain (|{bound}| <= %g)\", {shown}, "
            f"{c_double(limit)}); return 1; }}"]
    return lines + ["    return 0;", "}"]


def sides_c(fmu):
    """``gen_sides``: each load transfer ratio's left and right tire loads, summed in the
    Python's order."""
    lines = ["static void gen_sides(const double *g, double *left, double *right)", "{"]
    for k, (left, right) in enumerate(fmu.sides):
        lines.append(f"    left[{k}] = {' + '.join(f'g[{i}]' for i in left)};")
        lines.append(f"    right[{k}] = {' + '.join(f'g[{i}]' for i in right)};")
    return lines + ["}"]


def max_derivative_order(fmu):
    """The highest input derivative the model uses (the layer's derivatives[] stride)."""
    return max(v.derivative_order for v in fmu.interface().inputs)


def header_source(fmu, description2, description3=None, params=None):
    """The text of ``model_generated.h`` for the FMI 2.0 FMU of ``description2``, or with
    ``description3`` for the FMI 3.0 FMU (its token and arrays; its scalars are the FMI 2.0
    description's, in that order)."""
    rows = scalar_variables(description2)
    names = [r[0] for r in rows]
    inputs = [k for k, r in enumerate(rows) if r[1] == "input"]
    outputs = [k for k, r in enumerate(rows) if r[1] == "output"]
    n_parameters = sum(r[1] == "parameter" for r in rows)
    if inputs != list(range(n_parameters, n_parameters + len(fmu.inputs))) or \
            outputs != list(range(inputs[-1] + 1, len(rows))):
        raise ValueError(f"the {fmu.label} FMU's variables are not parameters, inputs, outputs "
                         "in order")
    if len(outputs) != fmu.n_linear_outputs + len(fmu.sides):
        raise ValueError(f"the {fmu.label} FMU's outputs are not its linear ones and its "
                         "ratios")
    if names[:n_parameters] != fmu.parameters(params):
        raise ValueError(f"the {fmu.label} FMU's parameters are not its table's in order")
    orders = {v.name: v.derivative_order for v in fmu.interface().inputs}
    arrays, time_vr = fmi3_arrays(description3, names) if description3 else ([], None)
    token = (ET.fromstring(description3).get("instantiationToken") if description3
             else ET.fromstring(description2).get("guid"))
    parts = [
        "/* Generated by fmus/builder/native_contact.py: do not edit. */",
        "#include <math.h>", "#include <stdio.h>", "",
        f"#define GEN_TOKEN {c_string(token)}",
        f"#define GEN_LABEL {c_string(fmu.label)}",
        f"#define GEN_CONTACT_MODES {c_string(fmu.contact_modes)}",
        f"#define GEN_N_VARIABLES {len(rows)}",
        f"#define GEN_FIRST_INPUT {inputs[0]}",
        f"#define GEN_FIRST_OUTPUT {outputs[0]}",
        f"#define GEN_N_FORCES {N_FORCES}",
        f"#define GEN_MAX_STATE {c_double(MAX_STATE_MAGNITUDE)}",
        f"#define GEN_MAX_DERIVATIVE_ORDER {max(orders.values())}",
        f"#define GEN_LINEAR_OUTPUTS {fmu.n_linear_outputs}",
        f"#define GEN_TIRE_LOADS {fmu.tire_loads}",
        f"#define GEN_N_RATIOS {len(fmu.sides)}", ""]
    parts += variables_c(rows, orders) + [""] + arrays_c(arrays, time_vr) + [""]
    parts += input_checks_c(fmu) + [""] + sides_c(fmu) + [""]
    parts.append(fmu.numbers_c(params, "gen"))
    parts.append("static double gen_force_offset(const double *P, const double *numbers)\n{\n"
                 f"    (void)P; (void)numbers;\n    return {fmu.force_offset_c};\n}}\n")
    parts.append(law_c_function(LOAD_TRANSFER_RATES_LAW, pointers=True))
    return "\n".join(parts) + "\n"


RUNTIME = ("lti.c", "lti.h", "expm.c", "expm.h", "model_messages.h")
"""The physics-free runtime files of ``fmus/native`` a native contact model compiles with."""
GLUE = "lti_model.c"
"""The model file's hand-written half (``fmus/native``): model.h over the runtime."""


def build_native(fmu, python_fmu2, target, python_fmu3=None, platforms=None, resources=None):
    """Write the native FMU ``target`` of ``fmu`` (FMI 2.0, or FMI 3.0 when ``python_fmu3``
    is given) with the variables of the Python-runtime FMUs ``python_fmu2`` (and
    ``python_fmu3``), whose modelDescriptions the slaves' tables wrote; returns its path."""
    from .native_model_build import PLATFORMS, build_native_fmu
    description2, description3 = native_tables.descriptions(python_fmu2, python_fmu3)
    source = native_tables.model_source(GLUE, header_source(fmu, description2, description3))
    return build_native_fmu(description3 or description2, source, target,
                            model_file=native_tables.model_file_name(source), runtime=RUNTIME,
                            platforms=tuple(platforms or PLATFORMS), resources=resources)
