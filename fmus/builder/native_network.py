"""The generated half of a native pneumatic FMU: ``model_generated.h`` for
``native/network_model.c``.

Everything of the network in it is generated from the Python physics:

- the numbers the compiled kernel reads (its constants, the static state, the airsprings' law
  values) from the parameters, with the parameter checks as guards
  (:mod:`pneumaroll.network_c`);
- the kernel itself, translated from the generated Python kernel (:mod:`pneumaroll.kernel_c`:
  the RK4 sub-steps, the derivatives, the outputs);
- the airspring's area and volume laws (the stroke check), translated likewise.

The network's plan is the one of the FMU's start values: a parameter set that needs another
plan (a valve lag, the heat model, a transport delay the plan has no delayed hose for,
compliant airsprings) is refused by a guard naming why; such an FMU is built with
``--runtime python``.  Fixed and error-controlled sub-steps are both the plan's: the numbers
are traced with fixed ones, and the checks of a positive ``substep_tolerance`` come from a
second trace (:mod:`pneumaroll.stepping_c`).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

from pneumaroll import airspring, kernel_c, network, network_c, stepping_c, time_constants
from pneumaroll.interface import pneumatic_interface
from pneumaroll.layout import CORNERS
from pneumaroll.parameters import PneumaticParams
from pneumaroll.plan import NetworkPlan

from . import native_tables
from .native_constants import SUBSTEP_HEADER, substep_header
from .native_tables import arrays_c, c_string, fmi3_arrays, scalar_variables, variables_c

GLUE = "network_model.c"
RUNTIME = ("eigen.c", "eigen.h", "substep.c", "substep.h", "controlled.c", "controlled.h",
           "transit.c", "transit.h")

STRUCTURAL = {
    # boolean parameter: why its other value needs the Python runtime
    "transport_delay": "other delayed hoses (a kernel with their packets of air in transit)",
    "lump_hose_volume": "another set of node volumes",
}
"""The boolean parameters, whose values choose the network's formulas: the native model is
generated for the FMU's start values of these."""


def _prelude_free_kernel(plan):
    """The plan's kernel C with its entry points static (an FMU exports the FMI functions
    only: two FMUs in one process never see each other's kernel)."""
    source = kernel_c.c_source(plan)
    exported = ('#if defined(_WIN32)\n#define PR_EXPORT __declspec(dllexport)\n#else\n'
                '#define PR_EXPORT __attribute__((visibility("default")))\n#endif\n')
    if exported not in source:
        raise ValueError("the kernel's C no longer declares PR_EXPORT as this build expects")
    source = source.replace(exported, "#define PR_EXPORT static __attribute__((unused))\n", 1)
    # The generated code keeps the Python kernel's every local, some set and never read: not
    # an error of this build (the kernel's own compile does not use -Werror either).
    quiet = ["#pragma GCC diagnostic push", '#pragma GCC diagnostic ignored "-Wpragmas"',
             '#pragma GCC diagnostic ignored "-Wunknown-warning-option"',
             '#pragma GCC diagnostic ignored "-Wunused-but-set-variable"',
             '#pragma GCC diagnostic ignored "-Wunused-variable"',
             '#pragma GCC diagnostic ignored "-Wunused-parameter"',
             '#pragma GCC diagnostic ignored "-Wunused-function"']
    return "\n".join(quiet + [source, "#pragma GCC diagnostic pop"])


def _layout_params(layout):
    return PneumaticParams.for_layout(layout)


def _booleans_c(rows, params, free=()):
    """``gen_structure_problem``: a boolean parameter away from the value the model was
    generated for (but those of ``free``, whose other value changes nothing of the model)."""
    names = [r[0] for r in rows]
    lines = ["static const char *gen_structure_problem(const double *values)", "{"]
    for name in (n for n in STRUCTURAL if n not in free):
        value = bool(getattr(params, name))
        k = names.index(name)
        lines.append(f"    if ((values[{k}] != 0.0) != {int(value)}) return "
                     f"{c_string(f'pneumatics.{name} = {str(not value).lower()} needs ' + STRUCTURAL[name] + ': this native FMU was generated for ' + str(value).lower() + '; build it with --runtime python')};")
    return lines + ["    return NULL;", "}"]


def _traced_index_c(rows, traced):
    names = [r[0] for r in rows]
    missing = [n for n in traced if n not in names]
    if missing:
        raise ValueError(f"the FMU has no parameter {missing[0]!r} the network reads")
    return [f"static const int GEN_TRACED[{len(traced)}] = "
            f"{{{', '.join(str(names.index(n)) for n in traced)}}};"]


def _delay_changes_plan(layout, plan, params):
    """Whether the other value of ``transport_delay`` gives the layout delayed hoses other
    than ``plan``'s (the balanced layout's hoses all end at a junction: it has none either
    way)."""
    other = NetworkPlan.from_layout(layout, transport_delay=not params.transport_delay)
    return other.delayed_hoses != plan.delayed_hoses


def _stepping_c(layout, params, plan, traced, names):
    """The defines and the checks the sub-stepping needs (:mod:`pneumaroll.stepping_c`)."""
    delays = [params.transport_delay]
    if not _delay_changes_plan(layout, plan, params):
        delays.append(not params.transport_delay)
    ends = [(plan.hoses[k].a.index, plan.hoses[k].b.index) for k in plan.delayed_hoses]
    defines = [
        f"#define GEN_P_SUBSTEP_TOLERANCE {traced.trace.parameters.index('substep_tolerance')}",
        f"#define GEN_TRANSPORT_DELAY {names.index('transport_delay')}",
        f"#define GEN_N_DELAYED {len(ends)}"]
    if ends:  # read only where the plan has delayed hoses
        defines += [
            f"static const char *const GEN_DELAYED_NAMES[{len(ends)}] = "
            + "{" + ", ".join(c_string(plan.hose_names[k]) for k in plan.delayed_hoses) + "};",
            f"static const int GEN_DELAYED_ENDS[{len(ends)}][2] = "
            + "{" + ", ".join("{%d, %d}" % e for e in ends) + "};"]
    checks = stepping_c.controlled_checks_c(layout, params, delays, traced.trace.parameters)
    return defines, checks, len(delays) > 1


def header_source(layout, description2, description3=None):
    """The text of ``model_generated.h`` for the pneumatic FMU of ``layout``."""
    params = stepping_c.fixed_substeps(_layout_params(layout))
    traced = network_c.trace_network(layout, params)
    stepping_c.check_numbers_free_of_tolerance(traced)
    plan = traced.plan
    rows = scalar_variables(description2)
    names = [r[0] for r in rows]
    interface = pneumatic_interface(layout)
    orders = {v.name: v.derivative_order for v in interface.inputs}
    arrays, time_vr = fmi3_arrays(description3, names) if description3 else ([], None)
    token = (ET.fromstring(description3).get("instantiationToken") if description3
             else ET.fromstring(description2).get("guid"))
    first_output = names.index(interface.outputs[0].name)
    jacobian = time_constants.jacobian_states(plan)
    parts = [
        "/* Generated by fmus/builder/native_network.py: do not edit. */",
        "#include <math.h>", "#include <stddef.h>", "",
        f"#define GEN_TOKEN {c_string(token)}",
        f"#define GEN_N_VARIABLES {len(rows)}",
        f"#define GEN_X {names.index('x_' + CORNERS[0])}",
        f"#define GEN_V {names.index('v_' + CORNERS[0])}",
        f"#define GEN_FIRST_OUTPUT {first_output}",
        f"#define GEN_N_OUTPUTS {len(interface.outputs)}",
        f"#define GEN_MAX_SUBSTEP {names.index('max_substep')}",
        f"#define GEN_SUBSTEP_TOLERANCE {names.index('substep_tolerance')}",
        f"#define GEN_STROKE_JOUNCE {names.index('stroke_jounce')}",
        f"#define GEN_STROKE_REBOUND {names.index('stroke_rebound')}",
        f"#define GEN_N_STATE {plan.n_state}",
        f"#define GEN_N_CAP {plan.n_cap}",
        f"#define GEN_N_JUNCTIONS {len(plan.junction_names)}",
        f"#define GEN_MAX_MASS_RATIO {native_tables.c_double(_max_mass_ratio())}",
        f"#define GEN_MAX_DERIVATIVE_ORDER {max(orders.values())}",
        f"static const int GEN_JACOBIAN[{max(len(jacobian), 1)}] = "
        f"{{{', '.join(map(str, jacobian)) or '0'}}};",
        f"#define GEN_N_JACOBIAN {len(jacobian)}",
        f"#define GEN_N_VALVES {len(plan.valves)}",
        f"#define GEN_HAS_LAG {int(plan.has_lag)}",
        f"static const int GEN_SENSORS[{max(len(plan.valves), 1)}][2] = "
        + "{" + (", ".join("{%d, %d}" % (tuple(v.sensors) + (-1,))[:2] for v in plan.valves) or "{0, -1}") + "};",
        "static const char *const GEN_STATE_NAMES[GEN_N_STATE] = "
        + "{" + ", ".join(c_string(n) for n in plan.state_names) + "};",
        "static const char *const GEN_CORNERS[4] = {"
        + ", ".join(c_string(c) for c in CORNERS) + "};", ""]
    parts += variables_c(rows, orders) + [""] + arrays_c(arrays, time_vr) + [""]
    defines, checks, delay_free = _stepping_c(layout, params, plan, traced, names)
    parts += defines + [""]
    parts += _traced_index_c(rows, traced.trace.parameters) + [""]
    parts += _booleans_c(rows, params, ("transport_delay",) if delay_free else ()) + [""]
    parts.append(network_c.c_source(layout, params))
    parts.append(_prelude_free_kernel(plan))
    parts.append(checks)
    parts.append(kernel_c.law_c_function(airspring.AIRSPRING_AREA_LAW))
    parts.append(kernel_c.law_c_function(airspring.AIRSPRING_VOLUME_LAW))
    parts.append(kernel_c.law_c_function(network.VALVE_CROSSING_LAW))
    return "\n".join(parts) + "\n"


def _max_mass_ratio():
    from pneumaroll.stepper import MAX_MASS_RATIO
    return MAX_MASS_RATIO


def model_source(layout, description2, description3=None):
    """The native pneumatic model's one model file (:func:`.native_tables.model_source`)."""
    return native_tables.model_source(GLUE, header_source(layout, description2, description3))


def build_native(python_fmu2, target, python_fmu3=None, platforms=None, resources=None,
                 layout=None):
    """Write the native pneumatic FMU of ``layout`` to ``target`` (FMI 2.0, or FMI 3.0 when
    ``python_fmu3`` is given) with the variables of the Python-runtime FMUs; returns its
    path."""
    from .native_model_build import PLATFORMS, build_native_fmu
    description2, description3 = native_tables.descriptions(python_fmu2, python_fmu3)
    source = model_source(layout, description2, description3)
    return build_native_fmu(description3 or description2, source, target,
                            model_file=native_tables.model_file_name(source), runtime=RUNTIME,
                            platforms=tuple(platforms or PLATFORMS), resources=resources,
                            generated={SUBSTEP_HEADER: substep_header()})
