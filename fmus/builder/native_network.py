"""The generated half of a native pneumatic FMU: ``model_generated.h`` for
``native/network_model.c``.

Everything of the network in it is generated from the Python physics:

- the numbers the compiled kernel reads (its constants, the static state, the airsprings' law
  values) from the parameters, with the parameter checks as guards
  (:mod:`pneumaroll.network_c`);
- the kernel itself, translated from the generated Python kernel (:mod:`pneumaroll.kernel_c`:
  the RK4 sub-steps, the derivatives, the outputs);
- the airspring's area and volume laws (the stroke check), translated likewise.

The model carries one *variant* per plan a parameter set can select (a valve lag or none, the
heat model or none, rigid or radially compliant airsprings, ``lump_hose_volume`` true or
false): each variant's numbers traced on its own, one kernel per distinct plan shared by the
variants of that plan.  At initialisation the glue takes the first variant whose plan choice
holds for the parameters (:func:`pneumaroll.network.plan_choices`, traced:
:func:`pneumaroll.network_c.trace_plan_choice`).  ``transport_delay`` true and false are
variants too where the value changes which hoses are delayed (OE's three hoses between
airsprings; the balanced layout's hoses all end at a junction).  A compliant airspring's
pressure is a law (:data:`pneumaroll.airspring.COMPLIANT_PRESSURE_LAW`, its fixed-point
iteration) translated with the kernel; the heat model with compliant airsprings is the one
combination the Python refuses, and the model refuses it in its words.  A layout whose kernel
the C does not cover (a valve on a volume) is refused at the build naming why; such an FMU is
built with ``--runtime python``.  Fixed and error-controlled sub-steps are both every
variant's: its numbers are traced with fixed ones, and the checks of a positive
``substep_tolerance`` come from a trace of its parameter checks (:mod:`pneumaroll.stepping_c`).
"""
from __future__ import annotations

import dataclasses
import itertools
import re

from pneumaroll import airspring, kernel_c, network, network_c, stepping_c, time_constants
from pneumaroll.interface import pneumatic_interface
from pneumaroll.layout import CORNERS
from pneumaroll.parameters import ParameterError, PneumaticParams
from pneumaroll.plan import NetworkPlan
from pneumaroll.tracing import c_function

from . import native_tables
from .native_constants import SUBSTEP_HEADER, substep_header
from .native_tables import arrays_c, c_string, fmu_arrays_and_token, scalar_variables, variables_c


GLUE = "network_model.c"
RUNTIME = ("eigen.c", "eigen.h", "substep.c", "substep.h", "controlled.c", "controlled.h",
           "transit.c", "transit.h", "model_messages.h")

SWITCHES = {
    # plan choice: the parameter that switches it on, a value of it to trace with, what it is
    "has_lag": ("tau_valve", 0.05, "a valve spool lag"),
    "has_heat": ("heat_transfer_coefficient", 10.0, "the airsprings' heat model"),
    "compliant_springs": ("radial_compliance", 1e-9, "radially compliant airsprings"),
}
"""The plan choices of :func:`pneumaroll.network.plan_choices` a number switches, each with
the parameters that switch it (a valve's own ``tau_valve_<valve>`` too) and the value a
variant is traced at when the start values have it off: any value in the parameter's
plausible range (only the branches the physics takes on it are recorded; the C refuses a set
that would branch otherwise)."""


@dataclasses.dataclass
class Variant:
    """One plan a parameter set can select: the parameters it is traced at, its plan choice
    traced, and either the network traced (a variant the model carries) or why not."""

    params: object
    choice: object
    traced: object = None
    refused: str = ""
    delay_free: bool = False
    """Whether ``transport_delay`` changes nothing of this variant (no hose it would delay)."""


def _lags(layout, params):
    return [params.valve_parameter(v, "tau_valve") for v in layout.valves]


def _switched(layout, params, choice, on):
    """``params`` with plan choice ``choice`` on or off: its parameter (and each valve's own
    ``<parameter>_<valve>``) at the traced value, or 0."""
    name, value, _ = SWITCHES[choice]
    if network.plan_choices(params, _lags(layout, params))[choice] == on:
        return params
    fields = [f.name for f in dataclasses.fields(params)
              if f.name == name or f.name.startswith(name + "_")]
    return dataclasses.replace(params, **{f: value if on else 0.0 for f in fields})


def _plan_refusal(layout, choices):
    """Why the native model does not carry the plan of ``choices``, or "": a kernel the C
    translation does not cover (a valve on a capacitive node, whose flows the kernel asks of
    Python)."""
    plan = NetworkPlan.from_layout(layout, **choices)
    if not kernel_c.compilable(plan):
        valves = ", ".join(f"{layout.valves[i].name} feeds {layout.valves[i].port}"
                           for i in plan.cap_valves)
        return (f"a valve on a volume ({valves}): a kernel the C translation does not cover "
                "(it calls back into Python); build it with --runtime python")
    return ""


def start_refusal(layout):
    """Why no native pneumatic FMU of ``layout`` can be built (its start values' plan is one
    the native model does not carry), or "": checked before a build."""
    params = _layout_params(layout)
    return _plan_refusal(layout, network.plan_choices(params, _lags(layout, params)))


def _variant(layout, params):
    choices = network.plan_choices(params, _lags(layout, params))
    variant = Variant(params, network_c.trace_plan_choice(layout, params))
    variant.refused = _plan_refusal(layout, choices)
    if not variant.refused:
        try:
            variant.traced = network_c.trace_network(layout, params)
        except ParameterError as error:  # a choice this layout cannot take (the Python refuses it)
            variant.refused = f"{error}"
    return variant


def _delay_changes_plan(layout, params):
    """Whether the other value of ``transport_delay`` delays other hoses of ``layout``."""
    delayed = [NetworkPlan.from_layout(layout, transport_delay=d).delayed_hoses
               for d in (False, True)]
    return delayed[0] != delayed[1]


def variants(layout, params):
    """Every plan the parameters can select, the start values' first: each switch of
    :data:`SWITCHES` on and off, with ``lump_hose_volume`` true and false and, where it
    delays other hoses, ``transport_delay`` true and false (a variant the model does not
    carry is there once per choice, for its refusal)."""
    start = network.plan_choices(params, _lags(layout, params))
    found, refused = [], set()
    delays = ((params.transport_delay, not params.transport_delay)
              if _delay_changes_plan(layout, params) else (params.transport_delay,))
    sides = [(start[c], not start[c]) for c in SWITCHES] + [(params.lump_hose_volume,
                                                           not params.lump_hose_volume), delays]
    for combination in itertools.product(*sides):
        p = dataclasses.replace(params, lump_hose_volume=combination[-2],
                                transport_delay=combination[-1])
        for choice, on in zip(SWITCHES, combination):
            p = _switched(layout, p, choice, on)
        variant = _variant(layout, p)
        variant.delay_free = len(delays) == 1
        if not found and variant.refused:
            raise kernel_c.KernelTranslationError(f"the start values' network: {variant.refused}")
        if variant.refused and combination[:-2] in refused:
            continue  # lump_hose_volume and transport_delay do not change why
        if variant.refused:
            refused.add(combination[:-2])
        found.append(variant)
    return found


_KERNEL_NAME = re.compile(r"^(?:PR_EXPORT|static(?: inline)?)\s[^(;=]*?\b(pr_\w+)\s*\(", re.M)


def _renamed_kernel(plan, prefix):
    """The plan's kernel C (:func:`_prelude_free_kernel`) with each function it defines
    renamed ``<prefix>pr_...``: several kernels in one file."""
    source = _prelude_free_kernel(plan)
    names = sorted(set(_KERNEL_NAME.findall(source)), key=len, reverse=True)
    if not {"pr_step", "pr_outputs", "pr_derivatives"} <= set(names):
        raise ValueError("the kernel's C no longer defines pr_step, pr_outputs, pr_derivatives")
    return re.sub(r"\b(" + "|".join(names) + r")\b", lambda m: prefix + m.group(1), source)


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


def _traced_index_c(rows, traced):
    names = [r[0] for r in rows]
    missing = [n for n in traced if n not in names]
    if missing:
        raise ValueError(f"the FMU has no parameter {missing[0]!r} the network reads")
    return [f"static const int GEN_TRACED[{len(traced)}] = "
            f"{{{', '.join(str(names.index(n)) for n in traced)}}};"]


_QUIET = ["#pragma GCC diagnostic push", '#pragma GCC diagnostic ignored "-Wunused-parameter"']

VARIANT_TYPE = """\
typedef int (*GenNumbers)(const double *P, double *out);
typedef const char *(*GenControlled)(const double *P);
typedef struct {
    int lump_hose_volume;             /* the value it was generated for */
    int transport_delay;              /* the value it was generated for, -1: either */
    GenNumbers choice;                /* 0: the parameters select this variant's plan */
    GenNumbers numbers;               /* its numbers (network_c), NULL: not carried */
    const char *const *guard_text;
    const char *refused;              /* why not carried */
    int k_der, y0, k_out, springs, dead_bands, inv_scales, delays; /* where each part of the
                                                                     * numbers starts */
    int n_state, has_lag, n_jacobian;
    const int *jacobian;
    const char *const *state_names;
    int (*step)(const double *K, double *y, const double *x0, const double *v,
                const double *acc, double H, int n, double *pj, double *dpj);
    int (*outputs)(const double *K, const double *y, const double *x, const double *v,
                   const double *guess, double mass_in_transit, double *out);
    PrDerivatives derivatives;
    PrSubstep substep;                /* one sub-step (controlled and delayed steps) */
    GenControlled controlled;         /* NULL, or why a positive substep_tolerance is refused */
    int n_delayed;                    /* its delayed hoses */
    const int (*delayed_ends)[2];
    const char *const *delayed_names;
} GenVariant;
"""


def _variant_row(k, variant, kernel):
    """The C initialiser of variant ``k`` (``kernel``: the prefix of its plan's kernel)."""
    if variant.refused:
        return (f"    {{-1, -1, plan_choice{k}, NULL, NULL, {c_string(variant.refused)}, "
                "0, 0, 0, 0, 0, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, NULL, NULL, NULL, 0, "
                "NULL, NULL},")
    t, plan = variant.traced, variant.traced.plan
    offsets = [t.n_substep, t.n_substep + t.n_derivatives]
    offsets += [offsets[1] + t.n_state, offsets[1] + t.n_state + t.n_outputs]
    offsets.append(offsets[3] + 16)
    offsets.append(offsets[4] + plan.n_valves)   # the inverse error scales
    offsets.append(offsets[5] + plan.n_state)    # the delays
    if offsets[6] + len(plan.delayed_hoses) != len(t.numbers):
        raise ValueError("the traced network's numbers are not in the order the model reads")
    delay = -1 if variant.delay_free else int(variant.params.transport_delay)
    delayed = (f"{len(plan.delayed_hoses)}, GEN_DELAYED_ENDS{k}, GEN_DELAYED_NAMES{k}"
               if plan.delayed_hoses else "0, NULL, NULL")
    return (f"    {{{int(variant.params.lump_hose_volume)}, {delay}, plan_choice{k}, "
            f"network_numbers{k}, network_numbers{k}_guard_text, NULL, "
            f"{', '.join(map(str, offsets))}, "
            f"{plan.n_state}, {int(plan.has_lag)}, {len(time_constants.jacobian_states(plan))}, "
            f"GEN_JACOBIAN{k}, GEN_STATE_NAMES{k}, {kernel}pr_step, {kernel}pr_outputs, "
            f"{kernel}pr_derivatives, {kernel}pr_substep, network_controlled{k}, {delayed}}},")


def _variant_tables(k, variant, layout):
    plan = variant.traced.plan
    jacobian = time_constants.jacobian_states(plan)
    tables = [f"static const int GEN_JACOBIAN{k}[{max(len(jacobian), 1)}] = "
              f"{{{', '.join(map(str, jacobian)) or '0'}}};",
              f"static const char *const GEN_STATE_NAMES{k}[{plan.n_state}] = "
              + "{" + ", ".join(c_string(n) for n in plan.state_names) + "};"]
    delayed = plan.delayed_hoses
    if delayed:  # each delayed hose's end nodes and name (transit.c)
        tables += [f"static const int GEN_DELAYED_ENDS{k}[{len(delayed)}][2] = {{"
                   + ", ".join("{%d, %d}" % (plan.hoses[h].a.index, plan.hoses[h].b.index)
                               for h in delayed) + "};",
                   f"static const char *const GEN_DELAYED_NAMES{k}[{len(delayed)}] = {{"
                   + ", ".join(c_string(plan.hose_names[h]) for h in delayed) + "};"]
    stepping_c.check_numbers_free_of_tolerance(variant.traced)
    checks = stepping_c.controlled_checks_c(layout, variant.params, f"network_controlled{k}",
                                            variant.traced.trace.parameters)
    return tables + _QUIET + [checks, "#pragma GCC diagnostic pop"]


def variants_c(layout, params):
    """The C of every variant (:func:`variants`): the parameter checks, each variant's plan
    choice, numbers and tables, one kernel per distinct plan, and ``GEN_VARIANTS[]``; with
    the sizes the glue allocates for (the largest state and numbers)."""
    found = variants(layout, params)
    carried = [v for v in found if not v.refused]
    if any(v.traced.trace.parameters != carried[0].traced.trace.parameters for v in carried):
        raise ValueError("the variants' traces read the parameters in different orders")
    kernels, parts, rows = {}, [], []
    for k, variant in enumerate(found):
        parts += _QUIET + [c_function(variant.choice, f"plan_choice{k}", []),
                           "#pragma GCC diagnostic pop"]
        if variant.refused:
            rows.append(_variant_row(k, variant, ""))
            continue
        plan = variant.traced.plan
        digest = kernel_c.kernel_digest(plan)
        if digest not in kernels:
            kernels[digest] = f"k{len(kernels)}_"
            parts.append(_renamed_kernel(plan, kernels[digest]))
        parts.append(network_c.c_source(layout, name=f"network_numbers{k}",
                                        traced=variant.traced))
        parts += _variant_tables(k, variant, layout)
        rows.append(_variant_row(k, variant, kernels[digest]))
    head = [f"#define GEN_N_STATE {max(v.traced.plan.n_state for v in carried)}",
            f"#define GEN_N_DELAYED {max(len(v.traced.plan.delayed_hoses) for v in carried)}",
            f"#define GEN_MAX_NUMBERS {max(len(v.traced.numbers) for v in carried)}",
            f"#define GEN_N_PARAMETERS {len(carried[0].traced.trace.parameters)}",
            f"#define GEN_N_VARIANTS {len(found)}",
            f"#define GEN_N_KERNELS {len(kernels)}", VARIANT_TYPE] + _QUIET + [
            network_c.checks_source(carried[0].traced, "parameter_checks"),
            "#pragma GCC diagnostic pop"]
    return "\n".join(head + parts + ["static const GenVariant GEN_VARIANTS[GEN_N_VARIANTS] = {"]
                     + rows + ["};", ""]), carried[0].traced


def header_source(layout, description2, description3=None):
    """The text of ``model_generated.h`` for the pneumatic FMU of ``layout``."""
    params = stepping_c.fixed_substeps(_layout_params(layout))
    variants_source, traced = variants_c(layout, params)
    plan = traced.plan
    rows = scalar_variables(description2)
    names = [r[0] for r in rows]
    interface = pneumatic_interface(layout)
    orders = {v.name: v.derivative_order for v in interface.inputs}
    arrays, time_vr, token = fmu_arrays_and_token(description2, description3, names)
    first_output = names.index(interface.outputs[0].name)
    parts = [
        "/* Generated by fmus/builder/native_network.py: do not edit. */",
        "#include <math.h>", "#include <stddef.h>", '#include "substep.h"',
        '#include "controlled.h"', "",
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
        f"#define GEN_LUMP_HOSE_VOLUME {names.index('lump_hose_volume')}",
        f"#define GEN_TRANSPORT_DELAY {names.index('transport_delay')}",
        f"#define GEN_P_SUBSTEP_TOLERANCE {traced.trace.parameters.index('substep_tolerance')}",
        f"#define GEN_N_CAP {plan.n_cap}",
        f"#define GEN_N_JUNCTIONS {len(plan.junction_names)}",
        f"#define GEN_MAX_MASS_RATIO {native_tables.c_double(_max_mass_ratio())}",
        f"#define GEN_MAX_DERIVATIVE_ORDER {max(orders.values())}",
        f"#define GEN_N_VALVES {len(plan.valves)}",
        f"static const int GEN_SENSORS[{max(len(plan.valves), 1)}][2] = "
        + "{" + (", ".join("{%d, %d}" % (tuple(v.sensors) + (-1,))[:2] for v in plan.valves) or "{0, -1}") + "};",
        "static const char *const GEN_CORNERS[4] = {"
        + ", ".join(c_string(c) for c in CORNERS) + "};", ""]
    parts += variables_c(rows, orders) + [""] + arrays_c(arrays, time_vr) + [""]
    parts += _traced_index_c(rows, traced.trace.parameters) + [""]
    parts.append(variants_source)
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


LAYOUT_DOCUMENT_FILE = "pneumaroll_layout.json"
"""What a native layout file's FMU carries in its ``resources/``: the layout document, read by
``layout_fmu.layout_document_of`` (the Python-runtime FMU's is its slave script's
``layout_document``)."""


def build_native(python_fmu2, target, python_fmu3=None, platforms=None, resources=None,
                 layout=None):
    """Write the native pneumatic FMU of ``layout`` to ``target`` (FMI 2.0, or FMI 3.0 when
    ``python_fmu3`` is given) with the variables of the Python-runtime FMUs; returns its
    path."""
    from .native_model_build import PLATFORMS, build_native_fmu
    import json
    from pneumaroll.layout import BUILTIN_NAMES
    description2, description3 = native_tables.descriptions(python_fmu2, python_fmu3)
    source = model_source(layout, description2, description3)
    if layout is not None and layout.name not in BUILTIN_NAMES:  # a layout file's: for the SSP reader
        resources = {**(resources or {}),
                     LAYOUT_DOCUMENT_FILE: json.dumps(layout.to_dict(), indent=1).encode()}
    return build_native_fmu(description3 or description2, source, target,
                            model_file=native_tables.model_file_name(source), runtime=RUNTIME,
                            platforms=tuple(platforms or PLATFORMS), resources=resources,
                            generated={SUBSTEP_HEADER: substep_header()})
