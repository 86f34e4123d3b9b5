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
  Python call per FMI call, with the value-reference plan cached per request
  (:mod:`.fast_exchange`);
- takes the derivatives of its inputs (``fmi2SetRealInputDerivatives``, for the next step
  only) and gives its outputs' (``fmi2GetRealOutputDerivatives``) as far as the model's
  interface table says it can (``canInterpolateInputs``, ``maxOutputDerivativeOrder``);
- saves and restores *all* internal state (FMU state = plain JSON-able dict, checked for form
  and sense before it is restored: :mod:`.fmu_state`);
- writes a complete modelDescription.xml (:meth:`to_xml`): the runtime never reads it.

:class:`StepperSlave` adapts any physics :class:`~pneumaroll.stepping.Stepper` through those
hooks, its variables read from the model's interface table (:mod:`pneumaroll.interface`); the
two concrete slaves, :class:`PneumaticSlave` and :class:`TruckSlave`, only name their
parameters, interface and stepper, and the FMU scripts only choose one and name it.  The
modelDescription writer is :mod:`.model_description`, pythonfmu's reference-count workarounds
are :mod:`.pythonfmu_fixes`.
"""
from __future__ import annotations

import math
from abc import abstractmethod
from pathlib import Path

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

from . import bundle, model_description, model_description3, pythonfmu_fixes
from .fast_exchange import FastExchange
from .fmu_state import FmuStates

class PneumarollSlave(FastExchange, FmuStates, Fmi2Slave):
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
    fmi_version = 2  # the FMI version of the modelDescription the build writes (2 or 3)
    log_categories = dict(Fmi2Slave.log_categories)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        pythonfmu_fixes.compensate_findclass_decref(type(self))
        self.manifest = bundle.read_manifest(self.resources)
        self.phys = bundle.load_bundled(self.resources, "physics")
        self.description = self.model_description
        self.version = self.phys.__version__
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=15.0, step_size=1e-3)
        self._meta = []          # per value reference: (unit, start, display unit) for the XML
        self._elements = []      # per value reference: its interface.ArrayElement, or None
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
        self._derivatives = {}   # (input position, order) -> value, for the next step only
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
                  setter=None, start=None, display=None, element=None):
        cls = Boolean if kind == "Boolean" else Real
        initial = Fmi2Initial.exact if causality == Fmi2Causality.parameter else None
        var = cls(name, causality=causality, variability=variability, initial=initial,
                  description=description, getter=getter, setter=setter)
        self.register_variable(var, nested=False)
        self._meta.append((unit, start, display))
        self._elements.append(element)

    def _register_outputs(self, variables, describe=None):
        """Outputs (interface-table rows) read lazily from :meth:`_outputs` (position ``k``
        of the output list); ``describe(name)`` may replace the table's descriptions."""
        for k, var in enumerate(variables):
            self._out_vr[len(self._meta)] = k
            self._register(var.name, "Real", Fmi2Causality.output, Fmi2Variability.continuous,
                           var.unit, describe(var.name) if describe else var.description,
                           getter=(lambda k=k: self._outputs()[k]), display=var.display,
                           element=var.element)

    def _register_inputs(self, variables, store):
        """Real inputs (interface-table rows) written into the list ``store`` (position k);
        changing one marks the outputs stale (they may depend on it directly)."""
        for k, var in enumerate(variables):
            store[k] = var.start

            def setter(v, k=k):
                store[k] = float(v)
                self._dirty = True
            self._in_vr[len(self._meta)] = (store, k)
            self._register(var.name, "Real", Fmi2Causality.input, Fmi2Variability.continuous,
                           var.unit, var.description, getter=(lambda k=k: store[k]),
                           setter=setter, start=var.start, display=var.display,
                           element=var.element)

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
            pythonfmu_fixes.survive_fatal(self)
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
        derivatives = self._derivatives
        try:
            self._step(step_size, t_end)
        except self.phys.PhysicsError as exc:
            # The state or an input left the model's domain: the step is refused, the state
            # kept.  Any other exception is a bug: it reaches the FMI wrapper (fmi2Error with
            # the traceback logged), with the state restored all the same.
            self._restore(saved)
            self.log(f"step from t = {self._t!r} by {step_size!r} s discarded: {exc}",
                     Fmi2Status.discard)
            return False
        except Exception:
            self._restore(saved)
            pythonfmu_fixes.survive_fatal(self)
            raise
        self._t = t_end
        self._grid = (origin, H, k + 1)
        # Input derivatives hold for the step they were set before (the inputs' values stay
        # as set); a discarded step keeps them for the retry from the same instant.
        if derivatives:
            self._derivatives = {}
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

    def _provisional_rebuild(self):
        # Outputs read during initialisation follow the parameters set so far; an invalid set
        # is reported here as a warning and fails properly at exitInitializationMode.
        try:
            self._rebuild(self._current_params())
        except self.phys.ParameterError as exc:
            self.log(f"outputs use the previous parameters: {exc}", Fmi2Status.warning)
            self._params_used = dict(self._par)

    # ------------------------------------------------------------- input derivatives
    can_interpolate_inputs = False
    """FMI ``canInterpolateInputs`` (a :class:`StepperSlave` reads it from its interface)."""
    max_output_derivative_order = 0
    """FMI ``maxOutputDerivativeOrder`` (likewise)."""

    def _input_derivative_orders(self):
        """Per input position, the highest derivative order the model uses (0: none)."""
        return {}

    def get_real_output_derivatives(self, vrs, orders):
        """``fmi2GetRealOutputDerivatives``: the outputs' time derivatives at the current state
        and inputs (the binary has checked references and orders)."""
        table = self._output_derivatives()
        return [table[order - 1][self._out_vr[vr]] for vr, order in zip(vrs, orders)]

    def _output_derivatives(self):
        """Per order (1, 2, ...), the list of every output's time derivative."""
        raise NotImplementedError("this FMU gives no output derivatives")

    # ---------------------------------------------------------------- description
    def to_xml(self, model_options=None):
        """The complete modelDescription.xml (see :mod:`.model_description`; FMI 3.0 when the
        class's ``fmi_version`` is 3, :mod:`.model_description3`)."""
        writer = model_description3 if self.fmi_version == 3 else model_description
        root = writer.model_description(self, self._meta, self._output_dependencies())
        model_description.check_xml_text(root, self.phys.naming.xml_illegal)
        return root

    # ------------------------------------------------------------------ subclass API
    # The required hooks are abstract: a slave that misses one cannot be instantiated (a
    # TypeError naming it at fmi2Instantiate), instead of failing inside a later FMI call.
    @abstractmethod
    def _param_class(self):
        """The parameter set's class (a :class:`pneumaroll.parameters` table)."""

    @abstractmethod
    def _declare_io(self):
        """Register the inputs and outputs."""

    @abstractmethod
    def _build_model(self, params):
        """Build the model from validated parameters."""

    @abstractmethod
    def _step(self, H, t_end):
        """Advance the model by ``H`` to ``t_end``."""

    @abstractmethod
    def _compute_outputs(self, count):
        """The output vector (at least its first ``count`` entries valid)."""

    @abstractmethod
    def _core_state(self):
        """The model's state as JSON-able data (FMU state, undo of a failed step)."""

    @abstractmethod
    def _set_core_state(self, state):
        """Restore :meth:`_core_state`'s data."""

    @abstractmethod
    def _input_values(self):
        """The current inputs, in declaration order."""

    @abstractmethod
    def _set_input_values(self, values):
        """Restore :meth:`_input_values`."""

    @abstractmethod
    def _output_dependencies(self):
        """``{output name: [input names]}`` of direct feedthrough (ModelStructure)."""

    def _param_defaults(self):
        return {}

    def _start_at(self, t):
        """Put the freshly built model's clock at ``t`` (default: the model keeps no clock)."""

    def _snapshot(self):
        """What :meth:`_restore` needs to undo a failed step (default: the full core state)."""
        return self._core_state()

    def _restore(self, snapshot):
        self._set_core_state(snapshot)


class StepperSlave(PneumarollSlave):
    """The slave of any physics :class:`~pneumaroll.stepping.Stepper`: its variables are the
    rows of the model's interface table (:mod:`pneumaroll.interface`), its inputs one list in
    the table's order, its outputs the stepper's output vector.

    A subclass names the parameter class (:meth:`_param_class`), the interface
    (:meth:`_interface`) and how to build the stepper (:meth:`_make_stepper`).
    """

    @abstractmethod
    def _interface(self):
        """The model's interface table."""

    @abstractmethod
    def _make_stepper(self, params):
        """The physics stepper built from ``params``."""

    def _declare_io(self):
        self.interface = self._interface()
        inputs, outputs = self.interface.inputs, self.interface.outputs
        self._u = [0.0] * len(inputs)
        self.output_names = [v.name for v in outputs]
        self._register_inputs(inputs, self._u)
        self._register_outputs(outputs)

    @property
    def can_interpolate_inputs(self):
        return self.interface.interpolates_inputs

    @property
    def max_output_derivative_order(self):
        return self.interface.output_derivative_order

    def _input_derivative_orders(self):
        orders = getattr(self, "_orders_used", None)
        if orders is None:
            orders = self._orders_used = {k: v.derivative_order
                                          for k, v in enumerate(self.interface.inputs)}
        return orders

    def _output_derivatives(self):
        return self.stepper.output_derivatives(self._u, self._derivatives)

    def _build_model(self, params):
        self.stepper = self._make_stepper(params)
        self.stepper.t = self._t

    def _start_at(self, t):
        self.stepper.t = float(t)

    def _step(self, H, t_end):
        if self._derivatives:
            fresh = self.stepper.advance(H, self._u, self._derivatives)
            # The inputs moved along their polynomial: at the new time they are at its end
            # (what the outputs see until the host sets them again).
            self._u[:] = self.stepper.inputs_after(H, self._u, self._derivatives)
        else:
            fresh = self.stepper.advance(H, self._u)
        # The stepper adds H to its own clock; keep it on the FMU's t0 + k H grid instead.
        self.stepper.t = t_end
        if fresh is not None:  # the outputs at the new state, ready for the next getReal
            self._out, self._valid, self._dirty = fresh, len(fresh), False

    def _output_levels(self):
        return self.stepper.output_levels

    def _compute_outputs(self, count):
        try:
            return self.stepper.outputs(self._u, count)
        except self.phys.PhysicsError as exc:
            self.log(f"outputs undefined: {exc}", Fmi2Status.error)
            return [math.nan] * len(self.output_names)

    def _snapshot(self):
        return self.stepper.snapshot()

    def _restore(self, snapshot):
        self.stepper.restore(snapshot)

    def _core_state(self):
        return self.stepper.get_state()

    def _set_core_state(self, state):
        self.stepper.set_state(state)

    def _check_core_sense(self, core):
        try:
            self.stepper.check_restorable(core)
        except self.phys.PhysicsError as exc:
            raise ValueError(f"FMU state core: {exc}") from None

    def _input_values(self):
        return list(self._u)

    def _set_input_values(self, values):
        self._u[:] = [float(v) for v in values]

    def _output_dependencies(self):
        return {v.name: list(v.feedthrough) for v in self.interface.outputs}


class PneumaticSlave(StepperSlave):
    """Drive-axle pneumatic suspension of one plumbing layout: the built-in ``layout_name``,
    or the layout of ``layout_document`` (a layout file's, as ``Layout.to_dict`` writes it)."""

    layout_name = None
    layout_document = None

    def _param_class(self):
        # The layout's parameter set: the pneumatic parameters, one length per hose and each
        # element's own values (PneumaticParams.for_layout).
        return type(self._layout_params())

    def _param_defaults(self):
        return self._layout_params().as_dict()

    def _layout_params(self):
        layout = self.layout_name if self.layout_document is None else self._layout()
        return self.phys.PneumaticParams.for_layout(layout)

    def _layout(self):
        if self.layout_document is not None:
            return self.phys.Layout.from_dict(self.layout_document)
        return self.phys.get_layout(self.layout_name)

    def _interface(self):
        P = self.phys
        # This FMU's own generated kernels (another FMU of the same build may have loaded
        # the shared physics package from its folder, which holds only its layout's).
        P.kernel.add_module_folder(Path(self.resources) / self.manifest["physics"]
                                   / P.kernel.GENERATED_PACKAGE)
        self.layout = self._layout()
        return P.interface.pneumatic_interface(self.layout)

    def _make_stepper(self, params):
        self.network = self.phys.PneumaticNetwork(self.layout, params)
        self._beyond_stroke_logged = set()
        return self.phys.PneumaticStepper(self.network, t0=self._t)

    def _step(self, H, t_end):
        super()._step(H, t_end)
        for corner, end, limit in self.stepper.beyond_stroke(self._u[0:4]):
            self._log_beyond_stroke(corner, end, limit)

    def _log_beyond_stroke(self, corner, end, limit):
        """A warning, once per airspring and end, for a compression past the stroke: the end
        stop takes the load from there on, so such a run depends on the assumed stop (the
        step itself goes on)."""
        if (corner, end) in self._beyond_stroke_logged:
            return
        self._beyond_stroke_logged.add((corner, end))
        x = self._u[self.phys.CORNERS.index(corner)]
        self.log(f"x_{corner} = {x:.4g} m at t = {self._t:.6g} s is beyond the airspring's "
                 f"{end} stroke of {limit:.4g} m (stroke_{end}): the {end} stop acts, with its "
                 "assumed force law; logged once",
                 Fmi2Status.warning)


class TruckSlave(StepperSlave):
    """9-DOF tri-axle tractor, exact zero-order-hold discretisation per communication step."""

    def _param_class(self):
        return self.phys.TruckParams

    def _interface(self):
        return self.phys.interface.truck_interface(self.phys.TruckParams().F0)

    def _make_stepper(self, params):
        return self.phys.truck_stepper.TruckStepper(params, t0=self._t)


class YawPlaneSlave(StepperSlave):
    """The tractor-semitrailer's yaw plane, exact zero-order hold per communication step."""

    def _param_class(self):
        return self.phys.yaw_parameters.YawPlaneParams

    def _interface(self):
        return self.phys.interface.yaw_plane_interface()

    def _make_stepper(self, params):
        return self.phys.yaw_stepper.YawPlaneStepper(params, t0=self._t)


class SemitrailerSlave(StepperSlave):
    """The semitrailer's roll plane on its tandem, coupled at the fifth wheel; the tractor's
    exact piecewise zero-order hold per communication step."""

    def _param_class(self):
        return self.phys.semitrailer_parameters.SemitrailerParams

    def _interface(self):
        params = self.phys.semitrailer_parameters.SemitrailerParams()
        return self.phys.interface.semitrailer_interface(params.airspring_load)

    def _make_stepper(self, params):
        return self.phys.semitrailer_stepper.SemitrailerStepper(params, t0=self._t)
