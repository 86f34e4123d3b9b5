"""Vehicles as TOML files (docs/cli.md, "Vehicle files"): the units a run couples, each with
its parameters and its suspension layout.

::

    name = "tractor-semitrailer"
    description = "the paper's tractor towing a loaded 53 ft van semitrailer"
    yaw_plane = true              # steered: a yaw-plane FMU gives the tractor its a_y

    [[units]]
    name = "tractor"
    kind = "tractor"              # the truck FMU and its drive axles' pneumatic FMU
    layout = "balanced"           # optional: the drive axles' plumbing when the run names none
    [units.parameters]            # truck parameters, below the scenario's and --set's
    "r_phi" = "1.1 m"

    [[units]]
    name = "semitrailer"
    kind = "semitrailer"          # its yaw plane; with a layout its roll plane too
    layout = "trailer_cross"      # optional: its tandem's plumbing (a trailer layout or file);
                                  # the Semitrailer FMU and this layout's pneumatic FMU then
                                  # join the run, coupled one way (docs/model.md 11.6)
    [units.parameters]            # the yaw plane's and the roll plane's semitrailer parameters
    trailer_mass = "22680 kg"
    h_cg = "2.0 m"

    [yaw_plane.parameters]        # the yaw plane's tire parameters
    cornering_coefficient = 9.0

The built-in ``tractor`` is the paper's vehicle, driven by the scenario's ``a_y`` (every
result of a run without ``--vehicle`` is its); ``tractor-semitrailer`` adds the semitrailer's
yaw plane and its roll plane on the cross-connected tandem.  A unit's name is data, never a
path.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

from pneumaroll.errors import UserError
from pneumaroll.naming import did_you_mean
from pneumaroll.layout import TRAILER_LAYOUTS
from pneumaroll.parameters import ParameterError, TruckParams
from pneumaroll.semitrailer_parameters import SHARED_FIELDS, SemitrailerParams
from pneumaroll.yaw_parameters import TRACTOR_FIELDS, YawPlaneParams

from .plausibility import check_plausible
from .quantities import QuantityError, quantity
from .tomlfile import builtin_or_file, read_toml

BUILTIN_DIR = resources.files(__package__) / "builtin_vehicles"
DEFAULT_VEHICLE = "tractor"
"""The vehicle of a run that names none: the paper's tractor, driven by ``a_y``."""

UNIT_KINDS = ("tractor", "semitrailer")
_TOP_KEYS = {"name", "description", "yaw_plane", "units"}
_UNIT_KEYS = {"name", "kind", "layout", "parameters"}
_TIRE_FIELDS = tuple(n for n in YawPlaneParams.names()
                     if n not in TRACTOR_FIELDS and not n.startswith(("trailer", "kingpin",
                                                                         "fifth_wheel")))
_TRAILER_FIELDS = tuple(n for n in YawPlaneParams.names()
                        if n.startswith(("trailer_", "kingpin", "fifth_wheel")))
"""The yaw plane's parameters a semitrailer unit sets; the others (tires, tractor yaw inertia)
are the ``[yaw_plane.parameters]``; the tractor's geometry is the truck's."""
_ROLL_PLANE_FIELDS = tuple(n for n in SemitrailerParams.names() if n not in SHARED_FIELDS)
"""The semitrailer's roll-plane parameters of its own (its mass and lengths are the yaw
plane's rows, :data:`_TRAILER_FIELDS`)."""


class VehicleError(UserError):
    """A vehicle is unknown or its file malformed; one line naming the file and the problem."""


@dataclass(frozen=True)
class VehicleUnit:
    """One unit: its name (data), kind, drive-axle layout (tractor; None: the run's) and its
    parameters (SI, by name within its kind's table)."""

    name: str
    kind: str
    layout: str | None = None
    parameters: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Vehicle:
    name: str
    description: str = ""
    units: tuple = ()
    yaw_plane: bool = False
    yaw_parameters: dict = field(default_factory=dict)
    source: str = ""

    @property
    def tractor(self):
        return self.units[0]

    @property
    def trailer(self):
        return next((u for u in self.units if u.kind == "semitrailer"), None)

    @property
    def trailer_roll_plane(self):
        """Whether the semitrailer's roll plane and pneumatics join the run (its unit names
        a layout)."""
        return self.trailer is not None and self.trailer.layout is not None

    def without_trailer_roll_plane(self):
        """This vehicle with its semitrailer's yaw plane only (its unit without a layout)."""
        units = tuple(replace(u, layout=None) if u.kind == "semitrailer" else u
                      for u in self.units)
        return replace(self, units=units)

    def semitrailer_parameters(self):
        """The semitrailer's roll-plane parameters (:class:`SemitrailerParams`: the unit's,
        the yaw plane's mass and lengths among them)."""
        names = SemitrailerParams.names()
        return SemitrailerParams(**{k: v for k, v in self.trailer.parameters.items()
                                    if k in names})

    def truck_overrides(self):
        """The tractor's parameters as dotted overrides (``{"truck.r_phi": 1.1}``)."""
        return {f"truck.{k}": v for k, v in self.tractor.parameters.items()}

    def yaw_start(self, truck_params):
        """The yaw-plane FMU's start values: the tractor's geometry from the run's truck
        parameters, the semitrailer's (``trailer = false`` without one) and the tires'."""
        start = {name: getattr(truck_params, name) for name in TRACTOR_FIELDS}
        start.update(self.yaw_parameters)
        start["trailer"] = self.trailer is not None
        if self.trailer is not None:
            start.update({k: v for k, v in self.trailer.parameters.items()
                          if k in _TRAILER_FIELDS})
        return start


YAW_OVERRIDE_FIELDS = _TIRE_FIELDS + _TRAILER_FIELDS
"""The yaw plane's parameters a run may set as ``yaw.<name>`` (``--set``, a scenario's
``[parameters]``): the tires', the tractor's yaw inertia and the semitrailer's."""


def with_yaw_overrides(vehicle, overrides):
    """``vehicle`` with the yaw plane's parameters ``{name: value}`` (names without the
    ``yaw.`` prefix; values SI or with a unit) over its own, checked as a vehicle file's are
    (:class:`VehicleError`, one line)."""
    if not overrides:
        return vehicle
    if not vehicle.yaw_plane:
        raise VehicleError(f"yaw.{next(iter(overrides))}: the vehicle {vehicle.name!r} has no "
                           "yaw plane (--vehicle tractor-semitrailer)")
    values = _parameters(overrides, YawPlaneParams, YAW_OVERRIDE_FIELDS, "yaw")
    trailer = {k: v for k, v in values.items() if k in _TRAILER_FIELDS}
    if trailer and vehicle.trailer is None:
        raise VehicleError(f"yaw.{next(iter(trailer))}: the vehicle {vehicle.name!r} has no "
                           "semitrailer")
    units = tuple(replace(u, parameters={**u.parameters, **trailer}) if u.kind == "semitrailer"
                  else u for u in vehicle.units)
    tires = {k: v for k, v in values.items() if k in _TIRE_FIELDS}
    changed = replace(vehicle, units=units, yaw_parameters={**vehicle.yaw_parameters, **tires})
    try:
        YawPlaneParams(**changed.yaw_start(TruckParams(**changed.tractor.parameters)))
    except ParameterError as exc:
        raise VehicleError(f"yaw: {exc}") from None
    return changed


def builtin_names():
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def load_vehicle(spec):
    """A :class:`Vehicle` from a built-in name, a vehicle file, a Vehicle, or None (the
    default, :data:`DEFAULT_VEHICLE`)."""
    if isinstance(spec, Vehicle):
        return spec
    spec = DEFAULT_VEHICLE if spec is None else spec
    return read_vehicle(builtin_or_file(spec, BUILTIN_DIR, VehicleError, "vehicle"))


def read_vehicle(path):
    path = Path(path)
    doc, _ = read_toml(path, VehicleError, "vehicle file")
    try:
        return from_dict(doc, source=str(path), base=path.parent)
    except (VehicleError, QuantityError, ParameterError) as exc:
        raise VehicleError(f"{path}: {exc}") from None


def _refuse_unknown(table, allowed, where):
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise VehicleError(f"{where}unknown key {unknown[0]!r}"
                           f"{did_you_mean(unknown[0], sorted(allowed))}")


def _parameters(table, cls, allowed, where):
    """``table``'s values in SI, each a parameter of ``cls`` among ``allowed``, checked."""
    if not isinstance(table, dict):
        raise VehicleError(f"{where} must be a table, got {table!r:.40}")
    units = {row[0]: row[2] for row in cls.table()}
    plausible = cls.plausible_ranges()
    out = {}
    for name, value in table.items():
        if name not in allowed:
            why = ("; it is the truck's: set truck." + name) if (
                cls is YawPlaneParams and name in TRACTOR_FIELDS) else did_you_mean(
                name, list(allowed))
            raise VehicleError(f"{where}: {name!r} is not one of its parameters{why}")
        si = value if isinstance(value, bool) else quantity(value, f"{where}.{name}", units[name])
        check_plausible(f"{where}.{name}", si, units[name], plausible.get(name), value)
        try:
            out[name] = cls.check_one(name, si)
        except ParameterError as exc:
            raise VehicleError(f"{where}.{exc}") from None
    return out


def _unit(doc, index, base):
    where = f"units[{index}]"
    if not isinstance(doc, dict):
        raise VehicleError(f"{where} must be a table ([[units]])")
    _refuse_unknown(doc, _UNIT_KEYS, f"{where}: ")
    kind = doc.get("kind")
    if kind not in UNIT_KINDS:
        raise VehicleError(f"{where}: kind must be one of {', '.join(UNIT_KINDS)}, got {kind!r:.40}")
    name = doc.get("name", kind)
    if not isinstance(name, str) or not name.strip():
        raise VehicleError(f"{where}: name must be a non-empty string")
    layout = doc.get("layout")
    if layout is not None:
        if not isinstance(layout, str):
            raise VehicleError(f"{where}: layout must be a layout name or file, got {layout!r:.40}")
        if layout.endswith(".toml"):
            layout = str((base / layout)) if not Path(layout).is_absolute() else layout
        elif kind == "semitrailer" and layout not in TRAILER_LAYOUTS:
            raise VehicleError(f"{where}: a semitrailer's layout is a trailer layout "
                               f"({', '.join(TRAILER_LAYOUTS)}) or a layout file, got "
                               f"{layout!r:.40}{did_you_mean(layout, list(TRAILER_LAYOUTS))}")
    table = doc.get("parameters", {})
    if kind == "tractor":
        params = _parameters(table, TruckParams, TruckParams.names(), f"{where}.parameters")
    else:
        params = _trailer_parameters(table, f"{where}.parameters")
    return VehicleUnit(name.strip(), kind, layout, params)


def _trailer_parameters(table, where):
    """A semitrailer unit's parameters: the yaw plane's rows and the roll plane's own, each
    checked by its table; the roll plane's set checked whole (its geometry, its loads)."""
    if not isinstance(table, dict):
        raise VehicleError(f"{where} must be a table, got {table!r:.40}")
    roll = {k: v for k, v in table.items() if k in _ROLL_PLANE_FIELDS}
    params = _parameters({k: v for k, v in table.items() if k not in roll}, YawPlaneParams,
                         _TRAILER_FIELDS + _ROLL_PLANE_FIELDS, where)
    params.update(_parameters(roll, SemitrailerParams, _ROLL_PLANE_FIELDS, where))
    try:
        SemitrailerParams(**{k: v for k, v in params.items() if k in SemitrailerParams.names()})
    except ParameterError as exc:
        raise VehicleError(f"{where}: {exc}") from None
    return params


def from_dict(doc, source="", base=Path(".")):
    _refuse_unknown(doc, _TOP_KEYS, "")
    name = doc.get("name", Path(source).stem if source else "vehicle")
    if not isinstance(name, str) or not name.strip():
        raise VehicleError("name must be a non-empty string")
    units = doc.get("units")
    if not isinstance(units, list) or not units:
        raise VehicleError("a vehicle needs its units ([[units]] tables, the tractor first)")
    units = tuple(_unit(u, i, base) for i, u in enumerate(units))
    kinds = [u.kind for u in units]
    if kinds[0] != "tractor" or kinds.count("tractor") != 1 or kinds.count("semitrailer") > 1:
        raise VehicleError(f"units must be one tractor, first, and at most one semitrailer; got "
                           f"{', '.join(kinds)}")
    names = [u.name for u in units]
    if len(set(names)) != len(names):
        raise VehicleError(f"two units are named {next(n for n in names if names.count(n) > 1)!r}")
    yaw = doc.get("yaw_plane", False)
    yaw_parameters = {}
    if isinstance(yaw, dict):
        _refuse_unknown(yaw, {"parameters"}, "yaw_plane: ")
        yaw_parameters = _parameters(yaw.get("parameters", {}), YawPlaneParams, _TIRE_FIELDS,
                                     "yaw_plane.parameters")
        yaw = True
    if not isinstance(yaw, bool):
        raise VehicleError(f"yaw_plane must be true, false or a table, got {yaw!r:.40}")
    if "semitrailer" in kinds and not yaw:
        raise VehicleError("a semitrailer needs the yaw plane (yaw_plane = true): its lateral "
                           "acceleration comes from it")
    vehicle = Vehicle(name.strip(), str(doc.get("description", "")), units, yaw, yaw_parameters,
                      source)
    if yaw:  # the whole yaw-plane set, checked together (kingpin load, axle positions)
        YawPlaneParams(**vehicle.yaw_start(TruckParams(**units[0].parameters)))
    return vehicle


def describe(vehicle):
    """One line: ``name: units (kind and layout; steered or a_y-driven) - description``."""
    units = ", ".join(f"{u.name} ({u.kind}{', ' + Path(u.layout).stem if u.layout else ''})"
                      for u in vehicle.units)
    how = "steered (yaw plane)" if vehicle.yaw_plane else "driven by a_y"
    return f"{vehicle.name}: {units}; {how}. {vehicle.description}".rstrip()


def split_overrides(vehicle, *layers):
    """``(vehicle, overrides, yaw)``: the dotted overrides of ``layers`` (each over the one
    before; the vehicle's tractor parameters below them all) without the yaw plane's
    ``yaw.<name>`` ones, which go into the returned vehicle (:func:`with_yaw_overrides`;
    ``yaw``: those names and values, without the prefix)."""
    merged = vehicle.truck_overrides()
    for layer in layers:
        merged.update(layer or {})
    yaw = {k[len("yaw."):]: merged.pop(k) for k in [k for k in merged if k.startswith("yaw.")]}
    return with_yaw_overrides(vehicle, yaw), merged, yaw
