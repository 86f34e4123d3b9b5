"""What every native model's generated header holds, from the FMU's modelDescription.

A native model file is a hand-written glue (``fmus/native/<glue>.c``: ``model.h`` over a
physics-free runtime) that includes ``model_generated.h``, which its builder writes: the
variables (names, value references, start values, FMI 3.0 arrays, read from the
modelDescription the Python slave's tables produce), and the model's generated numbers.  This
module holds the parts all builders share: the variable tables, and the one model file the
FMU's ``sources/`` carry (the header in place of its ``#include``).
"""
from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET

from .native_build import NATIVE_DIR

HEADER_NAME = "model_generated.h"


def c_string(text):
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def c_double(value):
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


def fmu_arrays_and_token(description2, description3, names):
    """The FMI 3.0 arrays and ``time``'s value reference of :func:`fmi3_arrays` (none for an
    FMI 2.0 FMU) and the token the FMU checks at instantiation: the FMI 3.0
    ``instantiationToken`` or the FMI 2.0 ``guid``."""
    if description3:
        token = ET.fromstring(description3).get("instantiationToken")
        return (*fmi3_arrays(description3, names), token)
    return [], None, ET.fromstring(description2).get("guid")


_CAUSALITY = {"parameter": "VAR_PARAMETER", "input": "VAR_INPUT", "output": "VAR_OUTPUT"}


def variables_c(rows, derivative_orders):
    lines = [f"static const ModelVariable GEN_VARIABLES[{len(rows)}] = {{"]
    for name, causality, start, boolean in rows:
        order = derivative_orders.get(name, 0)
        lines.append(f"    {{{c_string(name)}, {_CAUSALITY[causality]}, {c_double(start)}, "
                     f"-HUGE_VAL, HUGE_VAL, {order}, {int(boolean)}}},")
    return lines + ["};"]


def arrays_c(arrays, time_vr):
    lines = []
    for k, (_, _, elements) in enumerate(arrays):
        lines.append(f"static const size_t GEN_ELEMENTS_{k}[{len(elements)}] = "
                     f"{{{', '.join(map(str, elements))}}};")
    lines.append(f"static const ModelArray GEN_ARRAYS[{max(len(arrays), 1)}] = {{")
    for k, (name, vr, elements) in enumerate(arrays):
        lines.append(f"    {{{c_string(name)}, {vr}, {len(elements)}, GEN_ELEMENTS_{k}}},")
    lines.append("};")
    lines.append(f"#define GEN_N_ARRAYS {len(arrays)}")
    lines.append(f"#define GEN_TIME_VR {time_vr if time_vr is not None else 0}")
    return lines


def model_source(glue, header):
    """The one model file: the glue ``fmus/native/<glue>`` with its ``#include
    "model_generated.h"`` replaced by ``header``, so ``sources/`` holds it as one file."""
    text = (NATIVE_DIR / glue).read_text()
    include = f'#include "{HEADER_NAME}"\n'
    if include not in text:
        raise ValueError(f"{glue} does not include {HEADER_NAME}")
    return text.replace(include, f"/* {HEADER_NAME}, generated: */\n{header}\n", 1)


def model_file_name(source):
    """``model_<digest>.c``: the model file named by its content."""
    return f"model_{hashlib.sha256(source.encode()).hexdigest()[:16]}.c"


def descriptions(python_fmu2, python_fmu3=None):
    """The modelDescription texts of the Python-runtime FMUs (FMI 2.0, and 3.0 or None)."""
    import zipfile
    read = lambda path: zipfile.ZipFile(path).read("modelDescription.xml").decode()
    return read(python_fmu2), (read(python_fmu3) if python_fmu3 else None)
