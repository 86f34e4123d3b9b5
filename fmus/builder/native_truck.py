"""The generated half of the native truck FMU: ``model_generated.h`` for ``native/lti_model.c``.

The truck's native model is the physics-free runtime (``native/lti.c``, the exact steps of a
linear model with unilateral contacts) over numbers generated from the Python truck
(:mod:`pneumaroll.truck_c`).  This module writes the header that ties them to one FMU: its
variables (read from the modelDescription the Python slave's tables produce, so names, value
references and start values are that FMU's), which values are the model's inputs and outputs,
the inputs' domain (:attr:`pneumaroll.truck.TruckModel.INPUT_LIMITS`, refused as the Python
stepper refuses them) and the load transfer ratios (the law of :mod:`pneumaroll.truck`).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

from pneumaroll import truck, truck_c, truck_stepper
from pneumaroll.interface import truck_interface
from pneumaroll.kernel_c import law_c_function

HEADER_NAME = "model_generated.h"


def _c_string(text):
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_double(value):
    text = repr(float(value))
    return {"inf": "HUGE_VAL", "-inf": "-HUGE_VAL"}.get(text, text)


def scalar_variables(description2):
    """``[(name, causality, start, is_boolean)]`` in value-reference order (0, 1, ...) of an
    FMI 2.0 modelDescription."""
    root = ET.fromstring(description2)
    rows = []
    for k, var in enumerate(root.iter("ScalarVariable")):
        if int(var.get("valueReference")) != k:
            raise ValueError("the native model needs value references 0, 1, ... in order")
        kind = next(iter(var))
        start = kind.get("start", "0")
        value = 1.0 if start == "true" else 0.0 if start == "false" else float(start)
        rows.append((var.get("name"), var.get("causality"), value, kind.tag == "Boolean"))
    return rows


def fmi3_arrays(description3, names):
    """``[(name, value reference, [indices into values[]])]`` of every FMI 3.0 variable but
    ``time``: an array's elements are the FMI 2.0 scalars named ``<name>_<label>`` after its
    ``pneumaroll.elements`` annotation, a scalar is the scalar of its own name."""
    root = ET.fromstring(description3)
    index = {name: k for k, name in enumerate(names)}
    rows, time_vr = [], None
    for var in root.find("ModelVariables"):
        name, vr = var.get("name"), int(var.get("valueReference"))
        if var.get("causality") == "independent":
            time_vr = vr
            continue
        labels = var.find("Annotations/Annotation[@type='pneumaroll.elements']")
        if labels is not None:
            elements = [index[f"{name}_{label}"] for label in labels.text.split()]
        else:
            elements = [index[name]]
        rows.append((name, vr, elements))
    return rows, time_vr


_CAUSALITY = {"parameter": "VAR_PARAMETER", "input": "VAR_INPUT", "output": "VAR_OUTPUT"}


def _variables_c(rows, derivative_orders):
    lines = [f"static const ModelVariable GEN_VARIABLES[{len(rows)}] = {{"]
    for name, causality, start, boolean in rows:
        order = derivative_orders.get(name, 0)
        lines.append(f"    {{{_c_string(name)}, {_CAUSALITY[causality]}, {_c_double(start)}, "
                     f"-HUGE_VAL, HUGE_VAL, {order}, {int(boolean)}}},")
    return lines + ["};"]


def _arrays_c(arrays, time_vr):
    lines = []
    for k, (_, _, elements) in enumerate(arrays):
        lines.append(f"static const size_t GEN_ELEMENTS_{k}[{len(elements)}] = "
                     f"{{{', '.join(map(str, elements))}}};")
    lines.append(f"static const ModelArray GEN_ARRAYS[{max(len(arrays), 1)}] = {{")
    for k, (name, vr, elements) in enumerate(arrays):
        lines.append(f"    {{{_c_string(name)}, {vr}, {len(elements)}, GEN_ELEMENTS_{k}}},")
    lines.append("};")
    lines.append(f"#define GEN_N_ARRAYS {len(arrays)}")
    lines.append(f"#define GEN_TIME_VR {time_vr if time_vr is not None else 0}")
    return lines


def _input_checks_c():
    """``gen_input_problem``: the first input outside the truck's domain, in the words of
    :meth:`pneumaroll.truck.TruckModel.check_inputs` (u: the model's inputs, F - F0 first)."""
    limits = truck.TruckModel.INPUT_LIMITS
    lines = ["static int gen_input_problem(const double *u, double F0, char *why, size_t size)",
             "{"]
    for k, name in enumerate(truck.INPUT_NAMES):
        kind = "dF" if name.startswith("dF") else "z_r" if name.startswith("z_r") else "a_y"
        label = name[1:] if kind == "dF" else name
        shown = "u[%d] + F0" % k if kind == "dF" else "u[%d]" % k
        bound = "F - F0" if kind == "dF" else kind
        lines += [
            f"    if (!isfinite(u[{k}])) {{ snprintf(why, size, \"truck input {label} is not "
            f"finite (%.17g)\", {shown}); return 1; }}",
            f"    if (fabs(u[{k}]) > {_c_double(limits[kind])}) {{ snprintf(why, size, \"truck "
            f"input {label} = %.17g is outside the model's domain (|{bound}| <= %g)\", {shown}, "
            f"{_c_double(limits[kind])}); return 1; }}"]
    return lines + ["    return 0;", "}"]


def max_derivative_order():
    """The highest input derivative the truck uses (the layer's derivatives[] stride)."""
    return max(v.derivative_order for v in truck_interface().inputs)


def header_source(description2, description3=None, params=None):
    """The text of ``model_generated.h`` for the FMI 2.0 FMU of ``description2``, or with
    ``description3`` for the FMI 3.0 FMU (its token and arrays; its scalars are the FMI 2.0
    description's, in that order)."""
    rows = scalar_variables(description2)
    names = [r[0] for r in rows]
    inputs = [k for k, r in enumerate(rows) if r[1] == "input"]
    outputs = [k for k, r in enumerate(rows) if r[1] == "output"]
    n_parameters = sum(r[1] == "parameter" for r in rows)
    if inputs != list(range(n_parameters, n_parameters + truck.N_INPUT)) or \
            outputs != list(range(inputs[-1] + 1, len(rows))):
        raise ValueError("the truck FMU's variables are not parameters, inputs, outputs in order")
    orders = {v.name: v.derivative_order for v in truck_interface().inputs}
    arrays, time_vr = fmi3_arrays(description3, names) if description3 else ([], None)
    token = (ET.fromstring(description3).get("instantiationToken") if description3
             else ET.fromstring(description2).get("guid"))
    traced_names = truck_c.trace_truck(params).trace.parameters
    if names[:n_parameters] != traced_names:
        raise ValueError("the truck FMU's parameters are not TruckParams' in order")
    parts = [
        "/* Generated by fmus/builder/native_truck.py: do not edit. */",
        "#include <math.h>", "#include <stdio.h>", "",
        f"#define GEN_TOKEN {_c_string(token)}",
        f"#define GEN_N_VARIABLES {len(rows)}",
        f"#define GEN_FIRST_INPUT {inputs[0]}",
        f"#define GEN_FIRST_OUTPUT {outputs[0]}",
        f"#define GEN_F0 {names.index('F0')}",
        f"#define GEN_N_FORCES 4",
        f"#define GEN_MAX_STATE {_c_double(truck_stepper.MAX_STATE_MAGNITUDE)}",
        f"#define GEN_MAX_DERIVATIVE_ORDER {max(orders.values())}",
        f"#define GEN_TIRE_LOADS {truck.TIRE_LOADS.start}",
        "static const int GEN_CONTACT_ROWS[6] = {"
        + ", ".join(str(truck.TIRE_LOADS.start + k) for k in range(6)) + "};", ""]
    parts += _variables_c(rows, orders) + [""] + _arrays_c(arrays, time_vr) + [""]
    parts += _input_checks_c() + [""]
    parts.append(truck_c.c_source(params))
    parts.append(law_c_function(truck_stepper.LOAD_TRANSFER_RATES_LAW, pointers=True))
    return "\n".join(parts) + "\n"


RUNTIME = ("lti.c", "lti.h", "expm.c", "expm.h")
"""The physics-free runtime files of ``fmus/native`` the native truck compiles with."""
GLUE = "lti_model.c"
"""The model file's hand-written half (``fmus/native``): model.h over the runtime."""


def model_source(description2, description3=None, params=None):
    """The native truck's one model file: the generated header followed by the glue (its
    ``#include "model_generated.h"`` in place), so ``sources/`` holds it as one file."""
    from .native_build import NATIVE_DIR
    glue = (NATIVE_DIR / GLUE).read_text()
    include = f'#include "{HEADER_NAME}"\n'
    if include not in glue:
        raise ValueError(f"{GLUE} does not include {HEADER_NAME}")
    header = header_source(description2, description3, params)
    return glue.replace(include, f"/* {HEADER_NAME}, generated: */\n{header}\n", 1)


def model_file_name(source):
    """``model_<digest>.c``: the model file named by its content."""
    import hashlib
    return f"model_{hashlib.sha256(source.encode()).hexdigest()[:16]}.c"


def build_native(python_fmu2, target, python_fmu3=None, platforms=None, resources=None):
    """Write the native truck FMU ``target`` (FMI 2.0, or FMI 3.0 when ``python_fmu3`` is
    given) with the variables of the Python-runtime FMUs ``python_fmu2`` (and
    ``python_fmu3``), whose modelDescriptions the slaves' tables wrote; returns its path."""
    import zipfile
    from .native_model_build import PLATFORMS, build_native_fmu
    description2 = zipfile.ZipFile(python_fmu2).read("modelDescription.xml").decode()
    description3 = (zipfile.ZipFile(python_fmu3).read("modelDescription.xml").decode()
                    if python_fmu3 else None)
    source = model_source(description2, description3)
    return build_native_fmu(description3 or description2, source, target,
                            model_file=model_file_name(source), runtime=RUNTIME,
                            platforms=tuple(platforms or PLATFORMS), resources=resources)
