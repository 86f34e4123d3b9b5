"""The model's units all come from the one unit table (``pneumaroll.units.UNITS``), and the
layouts' defaults from the layouts themselves."""
from pneumaroll.interface import pneumatic_interface, truck_interface, yaw_plane_interface
from pneumaroll.layout import LAYOUTS, OE
from pneumaroll.orchestrator.inputs.scenarios import FIELD_UNITS, INPUT_UNITS
from pneumaroll.parameters import PneumaticParams, TruckParams
from pneumaroll.units import UNIT_OF
from pneumaroll.yaw_parameters import YawPlaneParams


def _parameter_units():
    """The SI unit of every parameter (a user writes them: ``--set``, scenario files); flags
    have none."""
    return {row[2] for cls in (PneumaticParams, TruckParams, YawPlaneParams)
            for row in cls.table()} - {""}


def _model_units():
    """The SI unit of every parameter and FMU variable the models have."""
    units = _parameter_units()
    units |= {v.unit for v in truck_interface().variables}
    units |= {v.unit for v in pneumatic_interface(OE).variables}
    units |= {v.unit for v in yaw_plane_interface().variables}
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


def test_every_unit_of_the_models_is_a_row_of_the_unit_table():
    """Every SI unit a parameter or FMU variable has is a row of the unit table (so it has an
    FMI unit definition); those a user writes have a dimension (the units a value may be given
    in), and all but time, pure numbers and the heat transfer coefficient a display unit (plots, summaries, FMU DisplayUnit
    rows)."""
    units = _model_units()
    assert units <= set(UNIT_OF), sorted(units - set(UNIT_OF))
    written = _parameter_units() | set(INPUT_UNITS.values()) | set(FIELD_UNITS.values())
    assert all(UNIT_OF[u].dimension for u in written), sorted(u for u in written if not UNIT_OF[u].dimension)
    shown = {u for u in units if UNIT_OF[u].display}
    # Time, pure numbers and the heat model's coefficient (the paper has none) are shown in SI.
    assert units - shown <= {"1", "s", "W/(m2.K)"}, sorted(units - shown)
