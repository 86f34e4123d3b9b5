"""Tables that describe one concept in two places (because one cannot be derived from the
other without changing what the FMUs bundle) agree: each pair is tied here."""
from pneumaroll.fmus.units import BASE_EXPONENTS
from pneumaroll.interface import pneumatic_interface, truck_interface
from pneumaroll.layout import LAYOUTS, OE
from pneumaroll.orchestrator.inputs.quantities import DIMENSIONS
from pneumaroll.orchestrator.inputs.scenarios import FIELD_UNITS, INPUT_UNITS
from pneumaroll.parameters import PneumaticParams, TruckParams
from pneumaroll.units import DISPLAY_UNITS

SI_OF_DIMENSION = {units[0] for _, units in DIMENSIONS}
"""The SI unit of every dimension a user may write a value in (the first of its units)."""


def _parameter_units():
    """The SI unit of every parameter (a user writes them: ``--set``, scenario files); flags
    have none."""
    return {row[2] for cls in (PneumaticParams, TruckParams) for row in cls.table()} - {""}


def _model_units():
    """The SI unit of every parameter and FMU variable the models have."""
    units = _parameter_units()
    units |= {v.unit for v in truck_interface().variables}
    units |= {v.unit for v in pneumatic_interface(OE).variables}
    return units


def test_the_layout_defaults_of_the_parameters_are_the_layouts_own():
    """PneumaticParams.for_layout (used by the FMUs and the CLI) reads Layout.defaults (used by
    the reference and the network): each layout's dead band and hose diameter, from one table."""
    assert not hasattr(PneumaticParams, "LAYOUT_DEFAULTS")
    for name, layout in LAYOUTS.items():
        params = PneumaticParams.for_layout(name)
        assert all(getattr(params, k) == v for k, v in layout.defaults.items()), name
    assert PneumaticParams.for_layout("oe").hose_diameter == 0.006
    assert PneumaticParams.for_layout("balanced").hose_diameter == 0.01016


def test_every_unit_of_the_models_is_in_every_unit_table():
    """Every SI unit a parameter or FMU variable has can be written by a user (quantities),
    has an FMI unit definition (the FMU build) and, but for time and pure numbers, a display
    unit (plots, summaries, FMU DisplayUnit rows)."""
    written = _parameter_units() | set(INPUT_UNITS.values())
    assert written <= SI_OF_DIMENSION, sorted(written - SI_OF_DIMENSION)
    units = _model_units()
    assert units <= set(BASE_EXPONENTS), sorted(units - set(BASE_EXPONENTS))
    assert units - {"1", "s"} <= set(DISPLAY_UNITS), sorted(units - {"1", "s"} - set(DISPLAY_UNITS))


def test_the_unit_tables_are_keyed_by_the_same_si_units():
    """No table names an SI unit the others do not know (a typo would make a second unit)."""
    # angles are outputs only (roll, pitch): no parameter or input is written as one
    assert set(DISPLAY_UNITS) <= set(BASE_EXPONENTS) <= SI_OF_DIMENSION | {"rad"}
    assert set(INPUT_UNITS.values()) | set(FIELD_UNITS.values()) <= SI_OF_DIMENSION
