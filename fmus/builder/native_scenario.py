"""The generated half of the native scenario FMU: ``model_generated.h`` for
``native/scenario_model.c``.

The scenario player's data are its signals (the scenario in the FMU's resources,
:mod:`pneumaroll.signal_data`); this module writes them as C arrays: one node per signal
(its kind and numbers), each table's times and values, each sum's terms.  The shaped signals'
formulas are the laws of :mod:`pneumaroll.signals`, translated to C (:func:`pneumaroll.
kernel_c.law_c_function`), so the native player computes the Python one's operations in the
same order.  The variables come from the Python FMU's modelDescription, as for every native
model (:mod:`.native_tables`).
"""
from __future__ import annotations

import dataclasses
import json
import math
import zipfile

from pneumaroll import signal_data, signals
from pneumaroll.constants import G
from pneumaroll.kernel_c import law_c_function

from ..runtime.scenario_slave import SCENARIO_FILE, outputs_of
from . import native_tables
from .native_tables import (arrays_c, c_double, c_string, fmu_arrays_and_token, scalar_variables,
                            variables_c)

GLUE = "scenario_model.c"
RUNTIME = ("model_messages.h",)

SHAPES = tuple(signals.SHAPE_LAWS)
"""The shaped signals by class name; kind ``k`` of the C is ``SHAPES[k]``'s law."""
KINDS = {name: k for k, name in enumerate(SHAPES)}
KINDS.update({"Constant": len(SHAPES), "Table": len(SHAPES) + 1, "Sum": len(SHAPES) + 2,
              "TiltLateral": len(SHAPES) + 3})
"""The C's node kinds (``scenario_model.c``'s ``SIGNAL_CONSTANT`` etc. follow the shapes)."""
MAX_FIELDS = max(len(law.params) - 1 for law in signals.SHAPE_LAWS.values())


class _Nodes:
    """The signals flattened into C rows: nodes, table data and sum terms."""

    def __init__(self):
        self.rows, self.data, self.terms = [], [], []

    def add(self, signal, where):
        kind = type(signal).__name__
        if kind not in KINDS:
            raise signal_data.SignalDataError(f"{where}: a {kind} signal has no native form")
        index = len(self.rows)
        self.rows.append(None)
        numbers, first, count = [], 0, 0
        if kind in signals.SHAPE_LAWS:
            numbers = [getattr(signal, f.name) for f in dataclasses.fields(signal)]
        elif kind == "Constant":
            numbers = [signal.value]
        elif kind == "Table":
            first, count = len(self.data), len(signal.time)
            self.data += list(signal.time) + list(signal.value)
        else:
            # a sum's terms, or the one signal a tilt table's lateral load is of (its angle)
            terms = signal.terms if kind == "Sum" else (signal.angle,)
            if kind == "TiltLateral":
                numbers = [G]
            children = [self.add(term, f"{where}.terms[{i}]") for i, term in enumerate(terms)]
            first, count = len(self.terms), len(children)
            self.terms += children
        table = self.data[first:first + 2 * count] if kind == "Table" else []
        for value in numbers + table:
            if not math.isfinite(value):
                raise signal_data.SignalDataError(f"{where}: {value!r} is not a finite number")
        numbers += [0.0] * (MAX_FIELDS - len(numbers))
        self.rows[index] = (KINDS[kind], numbers, first, count)
        return index

    def c_lines(self, roots):
        lines = [f"static const double GEN_TABLE_DATA[{max(len(self.data), 1)}] = "
                 f"{{{', '.join(map(c_double, self.data or [0.0]))}}};",
                 f"static const int GEN_SUM_TERMS[{max(len(self.terms), 1)}] = "
                 f"{{{', '.join(map(str, self.terms or [0]))}}};",
                 f"static const SignalNode GEN_SIGNALS[{len(self.rows)}] = {{"]
        for kind, numbers, first, count in self.rows:
            lines.append(f"    {{{kind}, {{{', '.join(map(c_double, numbers))}}}, {first}, {count}}},")
        lines += ["};", f"static const int GEN_OUTPUT_SIGNAL[{len(roots)}] = "
                        f"{{{', '.join(map(str, roots))}}};"]
        return lines


def _shapes_c():
    """The laws, and ``gen_shape``: the value of shape ``kind`` with numbers ``a`` at ``t``."""
    parts = [law_c_function(signals.SHAPE_LAWS[name]) for name in SHAPES]
    parts.append(law_c_function(signals.TILT_LATERAL_LAW))
    lines = ["static double gen_shape(int kind, const double *a, double t)", "{",
             "    switch (kind) {"]
    for k, name in enumerate(SHAPES):
        law = signals.SHAPE_LAWS[name]
        args = ", ".join(["t"] + [f"a[{i}]" for i in range(len(law.params) - 1)])
        lines.append(f"    case {k}: return {law.name}({args});")
    lines += ["    default: return 0.0;", "    }", "}"]
    return "\n\n".join(parts + ["\n".join(lines)])


def scenario_signals(scenario):
    """The played signals in the order of the scenario's outputs (``outputs_of``: a steered
    scenario plays ``steer`` and ``speed`` for ``a_y``) from the scenario document (the Python
    slave's reading of it: an input not listed is 0)."""
    inputs, outputs = scenario.get("inputs", {}), outputs_of(scenario)
    unknown = sorted(set(inputs) - set(outputs))
    if unknown:
        raise signal_data.SignalDataError(f"{SCENARIO_FILE}: unknown input {unknown[0]!r}")
    return [signal_data.from_data(inputs[n], f"inputs.{n}") if n in inputs
            else signals.Constant(0.0) for n in outputs]


def header_source(description2, description3=None, scenario=None):
    """The text of ``model_generated.h`` for the FMI 2.0 FMU of ``description2`` (or, with
    ``description3``, the FMI 3.0 FMU) playing ``scenario`` (the resource's document)."""
    rows = scalar_variables(description2)
    names = [r[0] for r in rows]
    outputs = outputs_of(scenario or {})
    if names != list(outputs) or any(r[1] != "output" for r in rows):
        raise ValueError("the scenario FMU's variables are not its outputs in order")
    arrays, time_vr, token = fmu_arrays_and_token(description2, description3, names)
    nodes = _Nodes()
    roots = [nodes.add(signal, f"inputs.{name}")
             for name, signal in zip(outputs, scenario_signals(scenario or {}))]
    parts = ["/* Generated by fmus/builder/native_scenario.py: do not edit. */",
             "#include <math.h>", "",
             f"#define GEN_TOKEN {c_string(token)}",
             f"#define GEN_N_VARIABLES {len(rows)}",
             f"#define GEN_MAX_FIELDS {MAX_FIELDS}",
             f"enum {{ SIGNAL_CONSTANT = {KINDS['Constant']}, SIGNAL_TABLE = {KINDS['Table']}, "
             f"SIGNAL_SUM = {KINDS['Sum']}, SIGNAL_TILT = {KINDS['TiltLateral']} }};",
             "typedef struct { int kind; double a[GEN_MAX_FIELDS]; int first, count; } SignalNode;",
             ""]
    parts += variables_c(rows, {}) + [""] + arrays_c(arrays, time_vr) + [""]
    parts += nodes.c_lines(roots) + ["", _shapes_c()]
    return "\n".join(parts) + "\n"


def _scenario_of(python_fmu):
    """The scenario document in a Python-runtime scenario FMU's resources ({} without one)."""
    with zipfile.ZipFile(python_fmu) as archive:
        member = f"resources/{SCENARIO_FILE}"
        if member not in archive.namelist():
            return {}, None
        data = archive.read(member)
    return json.loads(data), data


def build_native(python_fmu2, target, python_fmu3=None, platforms=None, resources=None):
    """Write the native scenario FMU ``target`` (FMI 2.0, or 3.0 when ``python_fmu3`` is
    given) playing the scenario of the Python-runtime FMU ``python_fmu2``, which it carries in
    its resources too (the SSP reader and the master read it there); returns its path."""
    from .native_model_build import PLATFORMS, build_native_fmu
    description2, description3 = native_tables.descriptions(python_fmu2, python_fmu3)
    scenario, data = _scenario_of(python_fmu2)
    source = native_tables.model_source(GLUE, header_source(description2, description3, scenario))
    resources = dict(resources or {})
    if data is not None:
        resources[SCENARIO_FILE] = data
    return build_native_fmu(description3 or description2, source, target,
                            model_file=native_tables.model_file_name(source), runtime=RUNTIME,
                            platforms=tuple(platforms or PLATFORMS), resources=resources)
