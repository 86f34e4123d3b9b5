"""FMI behaviour shared by the pneumaroll FMUs (bundled into each FMU, see :mod:`.bundle`).

:class:`PneumarollSlave` is a ``pythonfmu.Fmi2Slave`` that

- registers every field of a physics parameter set as an FMU parameter (start value = default),
  plus the model's inputs and outputs, all with SI units, display units and descriptions;
- builds the physics model from the parameter values at ``exitInitializationMode`` (an invalid
  set fails initialisation with the parameter's name in the log);
- advances time on a ``t0 + k H`` grid and turns a ``PhysicsError`` during a step into
  ``fmi2Discard`` with the reason logged, the state left as it was before the step;
- recomputes outputs lazily, so outputs with direct feedthrough reflect inputs set after the
  last ``doStep``;
- answers ``fmi2GetReal`` / ``fmi2SetReal`` for inputs and outputs straight from its lists, one
  Python call per FMI call (pythonfmu's default calls one getter/setter closure per variable),
  with the value-reference plan cached per request;
- saves and restores *all* internal state (FMU state = plain JSON-able dict);
- writes a complete modelDescription.xml (:meth:`to_xml`): the runtime never reads it.

The two concrete slaves are :class:`PneumaticSlave` and :class:`TruckSlave`; the FMU scripts
only choose one and name it.
"""
from __future__ import annotations

import importlib
import math
import sys
import uuid
from pathlib import Path

import numpy as np
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

from . import bundle, units

STATE_FORMAT = 1
"""Version of the FMU-state layout (checked on restore)."""


_GLOBALS_KEPT = []


def _compensate_findclass_decref(cls):
    """Give the slave script's module namespace one more reference per instantiation.

    pythonfmu 0.7.0's ``findClass`` (run once per ``fmi2Instantiate``, right before this
    class's ``__init__``) releases a *borrowed* reference to the script module's ``__dict__``.
    Left alone, the second or third instance in one process frees that dict: the next
    instantiation fails ("module has no attribute ''") or worse, touches freed memory.  Holding
    one reference per call balances the count; ``fmi2Reset`` (which re-runs ``__init__`` without
    ``findClass``) only adds a reference that is never released, which is harmless.
    """
    module = sys.modules.get(cls.__module__)
    if module is not None:
        _GLOBALS_KEPT.append(module.__dict__)


def _survive_fatal(slave):
    """Keep alive what pythonfmu 0.7.0 releases twice after a Python exception.

    Its ``handle_py_exception`` decrements the class, the instance and the log queue when it
    reports ``fmi2Fatal``, and ``fmi2FreeInstance`` decrements them again: without an extra
    reference each, a host that frees the failed instance (as FMI allows) corrupts memory.
    Called right before an exception is allowed to reach pythonfmu.
    """
    _GLOBALS_KEPT.extend((type(slave), slave, slave.log_queue))


class PneumarollSlave(Fmi2Slave):
    """Common FMI behaviour; subclasses define the model through hooks.

    Required hooks: :meth:`_param_class`, :meth:`_declare_io`, :meth:`_build_model`,
    :meth:`_step`, :meth:`_compute_outputs` (``count``: how many leading outputs must be
    valid), :meth:`_core_state`, :meth:`_set_core_state`, :meth:`_input_values`,
    :meth:`_set_input_values`, :meth:`_output_dependencies`.  Optional: :meth:`_param_defaults`,
    :meth:`_output_levels` (cheaper leading parts of the outputs), :meth:`_start_at` (the
    model's clock at initialisation), :meth:`_snapshot` / :meth:`_restore` (what undoes a
    failed step).  A ``_step`` may leave fresh outputs in ``_out`` (with ``_valid`` and
    ``_dirty = False``); otherwise they are recomputed when read.
    """

    model_description = ""
    log_categories = dict(Fmi2Slave.log_categories)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _compensate_findclass_decref(type(self))
        self.manifest = bundle.read_manifest(self.resources)
        self.phys = bundle.load_bundled(self.resources, "physics")
        self.description = self.model_description
        self.version = self.phys.__version__
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=15.0, step_size=1e-3)
        self._meta = []          # per value reference: (unit, start) for the XML
        self._initialized = False
        self._t = 0.0            # time of the current state [s]
        self._grid = (0.0, 0.0, 0)  # (t_origin, H, k): t = t_origin + k H while H is constant
        self._out = []
        self._dirty = True
        self._out_vr = {}        # output value reference -> position in the output list
        self._in_vr = {}         # input value reference -> (store, position)
        self._get_plans = {}     # tuple of vrs -> (positions, outputs to compute) or None
        self._set_plans = {}     # tuple of vrs -> [(store, slice of it, slice of values)] or None
        self._params_used = None
        self._par = {}
        for name, default, unit, description, assumed in self._param_class().table():
            value = self._param_defaults().get(name, default)
            self._par[name] = value
            note = " [assumed]" if assumed else ""
            self._register(name, "Boolean" if isinstance(default, bool) else "Real",
                           Fmi2Causality.parameter, Fmi2Variability.fixed, unit,
                           description + note, getter=(lambda n=name: self._par[n]),
                           setter=(lambda v, n=name: self._set_param(n, v)), start=value)
        self._declare_io()
        self._rebuild(self._current_params())

    # ------------------------------------------------------------------ registration
    def _register(self, name, kind, causality, variability, unit, description, getter,
                  setter=None, start=None):
        cls = Boolean if kind == "Boolean" else Real
        initial = Fmi2Initial.exact if causality == Fmi2Causality.parameter else None
        var = cls(name, causality=causality, variability=variability, initial=initial,
                  description=description, getter=getter, setter=setter)
        self.register_variable(var, nested=False)
        self._meta.append((unit, start))

    def _register_outputs(self, names, describe, unit_of):
        """Outputs read lazily from :meth:`_outputs` (position ``k`` of the output list)."""
        for k, name in enumerate(names):
            self._out_vr[len(self._meta)] = k
            self._register(name, "Real", Fmi2Causality.output, Fmi2Variability.continuous,
                           unit_of(name), describe(name), getter=(lambda k=k: self._outputs()[k]))

    def _register_inputs(self, names, store, describe, unit_of, starts):
        """Real inputs written into the list ``store`` (position k); changing one marks the
        outputs stale (they may depend on it directly)."""
        for k, name in enumerate(names):
            store[k] = float(starts[k])

            def setter(v, k=k):
                store[k] = float(v)
                self._dirty = True
            self._in_vr[len(self._meta)] = (store, k)
            self._register(name, "Real", Fmi2Causality.input, Fmi2Variability.continuous,
                           unit_of(name), describe(name), getter=(lambda k=k: store[k]),
                           setter=setter, start=starts[k])

    # -------------------------------------------------------------------- parameters
    def _set_param(self, name, value):
        if self._initialized:
            # Parameters are 'fixed': they take effect at exitInitializationMode only.
            self.log(f"parameter {name} cannot change after initialisation; ignored",
                     Fmi2Status.warning)
            return
        self._par[name] = value
        self._dirty = True

    def _current_params(self):
        """The parameter set of the current values; raises ``ParameterError`` if invalid."""
        return self._param_class()(**self._par)

    def _rebuild(self, params):
        self._build_model(params)
        self._params_used = dict(self._par)
        self._dirty = True

    # ------------------------------------------------------------------- FMI calls
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t = float(start_time)
        self._grid = (self._t, 0.0, 0)

    def exit_initialization_mode(self):
        try:
            params = self._current_params()
        except self.phys.ParameterError as exc:
            self.log(f"invalid parameter: {exc}", Fmi2Status.error)
            _survive_fatal(self)
            raise
        if self._par != self._params_used:
            self._rebuild(params)
        else:
            # The model built for these parameters has not moved (no step before this call):
            # only its clock needs the experiment's start time.  Building it again would
            # regenerate the pneumatic kernels, most of an FMU's load time.
            self._start_at(self._t)
        self._initialized = True

    def do_step(self, current_time, step_size):
        if current_time != self._t and abs(current_time - self._t) > 1e-9 * max(1.0, abs(self._t)):
            self.log(f"doStep at t = {current_time!r} but the FMU is at t = {self._t!r}; "
                     "continuing from the host's time", Fmi2Status.warning)
            self._t = float(current_time)
            self._grid = (self._t, 0.0, 0)
        origin, H, k = self._grid
        if step_size != H:
            origin, H, k = self._t, float(step_size), 0
        t_end = origin + (k + 1) * H
        saved = self._snapshot()
        self._dirty = True  # a subclass's _step may leave fresh outputs and clear it
        try:
            self._step(step_size, t_end)
        except (ValueError, ArithmeticError) as exc:
            # PhysicsError and ParameterError are ValueErrors; a math domain or overflow error
            # from a state gone wild is answered the same way: the step is refused, the state kept.
            self._restore(saved)
            self.log(f"step from t = {self._t!r} by {step_size!r} s discarded: {exc}",
                     Fmi2Status.discard)
            return False
        self._t = t_end
        self._grid = (origin, H, k + 1)
        return True

    def _outputs(self, count=None):
        """The output list, recomputed if stale, with at least its first ``count`` entries
        valid (``None``: all).  A subclass may compute a leading part more cheaply than all
        (:meth:`_output_levels`); ``count`` is then one of those parts' sizes."""
        count = count or len(self._out_vr)
        if self._dirty or self._valid < count:
            if not self._initialized and self._par != self._params_used:
                self._provisional_rebuild()
            self._out = self._compute_outputs(count)
            self._valid = count
            self._dirty = False
        return self._out

    _valid = 0  # how many leading entries of self._out are valid

    def _output_levels(self):
        """Counts of leading outputs (ascending) that :meth:`_compute_outputs` gives more
        cheaply than all of them; entries beyond the count asked for may be NaN or missing."""
        return ()

    # --------------------------------------------------------------- fast exchange
    def get_real(self, vrs):
        """``fmi2GetReal``: outputs straight from the output list (one recomputation at
        most); anything else (parameters, inputs) through pythonfmu's getters."""
        key = tuple(vrs)
        plan = self._get_plans.get(key, False)
        if plan is False:
            plan = self._get_plans[key] = self._plan_get(key)
        if plan is None:
            return super().get_real(vrs)
        positions, count = plan
        out = self._outputs(count)
        return [out[k] for k in positions]

    def _plan_get(self, vrs):
        index = self._out_vr
        if not vrs or not all(vr in index for vr in vrs):
            return None
        positions = [index[vr] for vr in vrs]
        need = max(positions) + 1
        # The cheapest leading part of the outputs that holds every position asked for.
        return positions, next((c for c in self._output_levels() if c >= need), len(index))

    def set_real(self, vrs, values):
        """``fmi2SetReal``: inputs written straight into their lists; anything else
        (parameters) through pythonfmu's setters."""
        key = tuple(vrs)
        plan = self._set_plans.get(key, False)
        if plan is False:
            plan = self._set_plans[key] = self._plan_set(key)
        if plan is None:
            return super().set_real(vrs, values)
        # Values arrive as Python floats (pythonfmu converts each fmi2Real).
        for store, start, stop, first, last in plan:
            store[start:stop] = values[first:last]
        self._dirty = True

    def _plan_set(self, vrs):
        """Slice assignments ``(store, start, stop, first, last)`` that write ``values`` for
        the input value references ``vrs``: runs of consecutive positions of one store become
        one slice (the truck's 15 inputs from the master are three)."""
        index = self._in_vr
        if not vrs or not all(vr in index for vr in vrs):
            return None
        plan = []
        for i, vr in enumerate(vrs):
            store, k = index[vr]
            if plan and plan[-1][0] is store and plan[-1][2] == k and plan[-1][4] == i:
                plan[-1][2] += 1
                plan[-1][4] += 1
            else:
                plan.append([store, k, k + 1, i, i + 1])
        return [tuple(p) for p in plan]

    def _provisional_rebuild(self):
        # Outputs read during initialisation follow the parameters set so far; an invalid set
        # is reported here as a warning and fails properly at exitInitializationMode.
        try:
            self._rebuild(self._current_params())
        except self.phys.ParameterError as exc:
            self.log(f"outputs use the previous parameters: {exc}", Fmi2Status.warning)
            self._params_used = dict(self._par)

    # ------------------------------------------------------------------- FMU state
    def _get_fmu_state(self):
        return {"format": STATE_FORMAT, "model": self.modelName, "hash": self.manifest["hash"],
                "params": dict(self._par), "params_used": dict(self._params_used),
                "initialized": self._initialized, "t": self._t, "grid": list(self._grid),
                "inputs": self._input_values(), "core": self._core_state()}

    def _set_fmu_state(self, state):
        if state.get("format") != STATE_FORMAT or state.get("model") != self.modelName:
            raise ValueError(f"FMU state of {state.get('model')!r} (format "
                             f"{state.get('format')!r}) cannot be restored into {self.modelName}")
        if state.get("hash") != self.manifest["hash"]:
            raise ValueError(f"FMU state was saved by a build with sources {state.get('hash')}, "
                             f"this FMU has {self.manifest['hash']}")
        if state["params_used"] != self._params_used:
            self._par = dict(state["params_used"])
            self._rebuild(self._current_params())
        self._par = dict(state["params"])
        self._initialized = bool(state["initialized"])
        self._t = float(state["t"])
        origin, H, k = state["grid"]
        self._grid = (float(origin), float(H), int(k))
        self._set_input_values(state["inputs"])
        self._set_core_state(state["core"])
        self._dirty = True

    # ---------------------------------------------------------------- description
    def to_xml(self, model_options=None):
        """The complete modelDescription.xml (units, descriptions, ModelStructure)."""
        guid = uuid.uuid5(uuid.NAMESPACE_URL, f"pneumaroll:{self.modelName}:{self.manifest['hash']}")
        root = Element("fmiModelDescription", {
            "fmiVersion": "2.0", "modelName": self.modelName, "guid": f"{{{guid}}}",
            "description": self.description, "version": self.version,
            "generationTool": f"pneumaroll {self.version} (sources {self.manifest['hash']}) with PythonFMU",
            "variableNamingConvention": "flat", "numberOfEventIndicators": "0"})
        SubElement(root, "CoSimulation", {
            "modelIdentifier": self.modelName, "needsExecutionTool": "true",
            "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
            "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"})
        used = {unit for unit, _ in self._meta if unit}
        root.append(units.unit_definitions(used, self._units_module(), self.phys.G))
        cats = SubElement(root, "LogCategories")
        for name, text in self.log_categories.items():
            SubElement(cats, "Category", name=name, description=text)
        de = self.default_experiment
        SubElement(root, "DefaultExperiment", startTime=repr(de.start_time),
                   stopTime=repr(de.stop_time), stepSize=repr(de.step_size))
        variables = SubElement(root, "ModelVariables")
        index = {}
        for vr, var in self.vars.items():
            index[var.name] = vr + 1
            variables.append(self._variable_xml(vr, var))
        structure = SubElement(root, "ModelStructure")
        outputs = [v for v in self.vars.values() if v.causality == Fmi2Causality.output]
        deps = self._output_dependencies()
        node = SubElement(structure, "Outputs")
        for var in outputs:
            ids = sorted(index[name] for name in deps.get(var.name, ()))
            SubElement(node, "Unknown", index=str(index[var.name]),
                       dependencies=" ".join(map(str, ids)))
        node = SubElement(structure, "InitialUnknowns")
        for var in outputs:
            # No dependency list: after initialisation an output may depend on any input or
            # parameter (the conservative statement).
            SubElement(node, "Unknown", index=str(index[var.name]))
        return root

    def _variable_xml(self, vr, var):
        unit, start = self._meta[vr]
        attrib = {"name": var.name, "valueReference": str(vr), "description": var.description,
                  "causality": var.causality.name, "variability": var.variability.name}
        if var.initial is not None:
            attrib["initial"] = var.initial.name
        element = Element("ScalarVariable", attrib)
        if isinstance(var, Boolean):
            SubElement(element, "Boolean", start=str(bool(start)).lower())
            return element
        typ = {}
        if unit:
            typ["unit"] = unit
            shown = units.default_display(unit, self._units_module(), self.phys.G)
            if shown:
                typ["displayUnit"] = shown
        if start is not None:
            typ["start"] = repr(float(start))
        SubElement(element, "Real", typ)
        return element

    def _units_module(self):
        # The package's __init__ does not import its units module; fetch it as a submodule.
        return importlib.import_module(f"{self.phys.__name__}.units")

    # ------------------------------------------------------------------ subclass API
    def _param_class(self):
        raise NotImplementedError

    def _param_defaults(self):
        return {}

    def _start_at(self, t):
        """Put the freshly built model's clock at ``t`` (default: the model keeps no clock)."""

    def _snapshot(self):
        """What :meth:`_restore` needs to undo a failed step (default: the full core state)."""
        return self._core_state()

    def _restore(self, snapshot):
        self._set_core_state(snapshot)


def _corner_unit(name):
    """SI unit of a pneumatic or truck interface variable from its name."""
    head = name.split("_")[0]
    return {"x": "m", "v": "m/s", "F": "N", "p": "Pa", "m": "kg", "mdot": "kg/s", "z": "m",
            "a": "m/s2", "roll": "rad", "pitch": "rad", "heave": "m"}[head]


class PneumaticSlave(PneumarollSlave):
    """Drive-axle pneumatic suspension of one plumbing layout (``layout_name``)."""

    layout_name = None

    def _param_class(self):
        return self.phys.PneumaticParams

    def _param_defaults(self):
        return self.phys.PneumaticParams.for_layout(self.layout_name).as_dict()

    def _declare_io(self):
        P = self.phys
        # This FMU's own generated kernels (another FMU of the same build may have loaded
        # the shared physics package from its folder, which holds only its layout's).
        P.kernel.add_module_folder(Path(self.resources) / self.manifest["physics"]
                                   / P.kernel.GENERATED_PACKAGE)
        self.layout = P.get_layout(self.layout_name)
        self.corners = list(P.CORNERS)
        self.output_names = P.network.layout_output_names(self.layout)
        self._x = [0.0] * 4
        self._v = [0.0] * 4
        self._register_inputs([f"x_{c}" for c in self.corners], self._x, _describe_pneumatic,
                              _corner_unit, [0.0] * 4)
        self._register_inputs([f"v_{c}" for c in self.corners], self._v, _describe_pneumatic,
                              _corner_unit, [0.0] * 4)
        self._register_outputs(self.output_names, _describe_pneumatic, _corner_unit)

    def _build_model(self, params):
        P = self.phys
        self.network = P.PneumaticNetwork(self.layout, params)
        self.stepper = P.PneumaticStepper(self.network, t0=self._t)

    def _start_at(self, t):
        self.stepper.t = float(t)

    def _step(self, H, t_end):
        self.stepper.step(H, self._x, self._v)
        # The stepper adds H to its own clock; keep it on the FMU's t0 + k H grid instead.
        self.stepper.t = t_end

    def _output_levels(self):
        return (4, 12)  # the forces need four pressures; pressures and masses no junction solve

    def _compute_outputs(self, count):
        st = self.stepper
        try:
            st.check_inputs(self._x, self._v)
        except self.phys.PhysicsError as exc:
            self.log(f"outputs undefined: {exc}", Fmi2Status.error)
            return [math.nan] * len(self.output_names)
        if count <= 4:
            # The generated forces: the first four outputs of outputs(), bit for bit.
            return self.network.forces(st.y, self._x)
        full = count > 12
        # The outputs are the physics library's outputs() of the FMU state and inputs, bit for
        # bit, whoever reads them how often: the junction solves of the valve flows start from
        # the stepper's extrapolated junction pressures, which are part of that state (a cold
        # start costs the balanced layout about five times as much).
        return self.phys.network.outputs(self.network, st.y, self._x, full=full,
                                         guess=st.junction_guess() if full else None,
                                         mass_in_transit=st.mass_in_transit() if st.transit else 0.0)

    def _snapshot(self):
        # The stepper undoes a failed step itself (PneumaticStepper.step); only air in transit
        # (transport delay) is mutated in place and needs a copy.
        st = self.stepper
        return st.get_state() if st.transit else None

    def _restore(self, snapshot):
        if snapshot is not None:
            self.stepper.set_state(snapshot)

    def _core_state(self):
        return self.stepper.get_state()

    def _set_core_state(self, state):
        self.stepper.set_state(state)

    def _input_values(self):
        return list(self._x) + list(self._v)

    def _set_input_values(self, values):
        self._x[:] = [float(v) for v in values[:4]]
        self._v[:] = [float(v) for v in values[4:8]]

    def _output_dependencies(self):
        """Forces and pressures follow the spring's own compression at once; a valve's net flow
        depends on its sensed compression and the pressures of the airsprings at its port."""
        deps = {}
        for c in self.corners:
            deps[f"F_{c}"] = [f"x_{c}"]
            deps[f"p_{c}"] = [f"x_{c}"]
        nodes = {n.name: n.kind for n in self.layout.nodes}
        for valve in self.layout.valves:
            corners = {valve.sensor}
            if nodes[valve.port] == "airspring":
                corners.add(valve.port)
            elif nodes[valve.port] == "junction":
                for hose in self.layout.hoses:
                    if valve.port in (hose.a, hose.b):
                        other = hose.b if hose.a == valve.port else hose.a
                        if nodes.get(other) == "airspring":
                            corners.add(other)
            deps[f"mdot_{valve.name}"] = [f"x_{c}" for c in sorted(corners)]
        return deps


def _describe_pneumatic(name):
    head, _, tail = name.partition("_")
    texts = {
        "x": "Compression (jounce positive) of airspring {}, from the truck",
        "v": "Compression rate of airspring {}, from the truck",
        "F": "Airspring force (p - p_a) A(x) of {} on body (up) and axle (down), to the truck",
        "p": "Absolute air pressure in airspring {}",
        "m": "Air mass in airspring {}",
        "mdot": "Net air flow of leveling valve {} into the airsprings (supply minus exhaust)",
    }
    if name == "m_total":
        return "Air in all capacitive nodes plus air in transit in the hoses"
    if name == "m_tank_used":
        return "Air taken from the supply tank since the start"
    if name == "m_vented":
        return "Air vented to atmosphere since the start"
    return texts[head].format(tail)


class TruckSlave(PneumarollSlave):
    """9-DOF tri-axle tractor, exact zero-order-hold discretisation per communication step."""

    def _param_class(self):
        return self.phys.TruckParams

    def _declare_io(self):
        P = self.phys
        corners = list(P.ALL_CORNERS)
        F0 = P.TruckParams().F0
        self._F = [0.0] * 4
        self._a = [0.0]
        self._zr = [0.0] * 6
        drive = [c for c in corners if c[0] in "mr"]
        self._register_inputs([f"F_{c}" for c in drive], self._F, _describe_truck, _corner_unit,
                              [F0] * 4)
        self._register_inputs(["a_y"], self._a, _describe_truck, _corner_unit, [0.0])
        self._register_inputs([f"z_r_{c}" for c in corners], self._zr, _describe_truck,
                              _corner_unit, [0.0] * 6)
        self.output_names = list(P.truck.OUTPUT_NAMES)
        self._register_outputs(self.output_names, _describe_truck,
                               lambda n: "N" if n.startswith("F_tire") else _corner_unit(n))

    def _build_model(self, params):
        truck = self.phys.truck
        self.model = truck.TruckModel(params)
        self.state = self.model.initial_state()
        self._step_matrix = (None, None)  # (H, M): truck.augmented_step_matrix, cached per H
        self._C = truck.augmented_output_matrix(self.model)
        self._F0 = self.model.params.F0
        limits = self.model.INPUT_LIMITS
        self._limits = (limits["dF"], limits["a_y"], limits["z_r"])
        # w = [state, F - F0, a_y, z_r, 1], preallocated: a step is the one product M @ w and
        # the outputs the one product C @ w.  w[:n] always equals self.state (every path that
        # replaces the state writes it there too).
        self._n = truck.N_STATE
        self._w = np.zeros(truck.N_AUGMENTED)
        self._w[-1] = 1.0

    def _step_matrix_for(self, H):
        h, M = self._step_matrix
        if h != H:
            M = self.phys.truck.augmented_step_matrix(self.model, H)
            self._step_matrix = (H, M)
        return M

    def _load_inputs(self):
        """Write the current inputs into ``w`` (one conversion of one list)."""
        F, F0 = self._F, self._F0
        self._w[self._n:-1] = [F[0] - F0, F[1] - F0, F[2] - F0, F[3] - F0, self._a[0], *self._zr]

    def _step(self, H, t_end):
        F, a, zr = self._F, self._a[0], self._zr
        F0 = self._F0
        lim_F, lim_a, lim_z = self._limits
        # Fast domain test: one C-level sum catches NaN and inf (min/max alone could skip a
        # NaN), then the limits; the model's own check names the offending input whenever
        # this one does not pass.
        if not (math.isfinite(sum(F) + a + sum(zr)) and max(F) - F0 <= lim_F
                and F0 - min(F) <= lim_F and abs(a) <= lim_a and max(zr) <= lim_z
                and min(zr) >= -lim_z):
            self.model.check_inputs(self.model.inputs(F, a, zr))
        M, C = self._step_matrix_for(H), self._C
        w = self._w
        self._load_inputs()
        # ndarray.dot is about twice as fast as @ on arrays this small (no ufunc machinery);
        # it returns a new array, so a snapshot of the old state stays valid.
        new = M.dot(w)
        w[:self._n] = new
        out = C.dot(w).tolist()
        # Every state component enters some output with a non-zero weight, so a state that
        # is no longer finite shows in their sum.
        if not math.isfinite(sum(out)):
            w[:self._n] = self.state
            raise self.phys.PhysicsError("truck state is no longer finite")
        self.state = new
        # The outputs at the new state and the present inputs, ready for the next getReal.
        self._out, self._valid, self._dirty = out, len(out), False

    def _compute_outputs(self, count):
        C, w, n = self._C, self._w, self._n  # w[:n] is the state already
        # Only the road heights reach the outputs.  The force and a_y slots keep the values of
        # the last accepted step (always finite; their columns of C are zero): a force set to
        # inf since then must not turn the outputs into 0 * inf = NaN.
        w[n + 5:-1] = self._zr
        if math.isfinite(sum(self._zr)):
            return C.dot(w).tolist()
        with np.errstate(invalid="ignore", over="ignore"):  # 0 * inf in the product: NaN out
            return C.dot(w).tolist()

    def _core_state(self):
        return self.state.tolist()

    def _set_core_state(self, state):
        values = [float(v) for v in state]
        if len(values) != len(self.state):
            raise ValueError(f"truck state has {len(values)} values, needs {len(self.state)}")
        self.state = self.model.initial_state()
        self.state[:] = values
        self._w[:self._n] = self.state

    def _snapshot(self):
        return self.state  # a step replaces the array, never writes into it

    def _restore(self, snapshot):
        self.state = snapshot
        self._w[:self._n] = snapshot

    def _input_values(self):
        return list(self._F) + list(self._a) + list(self._zr)

    def _set_input_values(self, values):
        self._F[:] = [float(v) for v in values[:4]]
        self._a[0] = float(values[4])
        self._zr[:] = [float(v) for v in values[5:11]]

    def _output_dependencies(self):
        """Tire loads follow the road height at once; everything else is state only."""
        return {f"F_tire_{c}": [f"z_r_{c}"] for c in self.phys.ALL_CORNERS}


def _describe_truck(name):
    if name.startswith("F_tire_"):
        return f"Tire normal load (static plus dynamic) at corner {name[7:]}"
    if name.startswith("z_r_"):
        return f"Road height under the {name[4:]} tire"
    fixed = {
        "a_y": "Vehicle lateral acceleration, ISO 8855 (towards the turn centre; right turn < 0)",
        "roll": "Body roll angle phi (> 0 raises the left side)",
        "pitch": "Body pitch angle theta (> 0 lowers the front)",
        "heave": "Body heave z (up) from static equilibrium",
    }
    if name in fixed:
        return fixed[name]
    head, _, corner = name.partition("_")
    return {"F": f"Absolute airspring force on the body at {corner} (static value F0), from the pneumatics",
            "x": f"Suspension compression (jounce positive) at {corner}",
            "v": f"Suspension compression rate at {corner}"}[head]
