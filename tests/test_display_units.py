"""Display units come from one place: the interface tables' variables name them, the units table
defines them, and the FMUs' modelDescription, results, figures and ``pneumaroll params`` all
show what those say."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pneumaroll import interface
from pneumaroll.layout import LAYOUTS
from pneumaroll.results import SimulationResult
from pneumaroll.units import DISPLAY_UNITS, display_unit

from fmu_host import unpacked

# Exact definitions, typed here independently of pneumaroll.units.
INCH, LBF, POUND = 0.0254, 4.4482216152605, 0.45359237
PSI = LBF / INCH**2
G = 9.80665

FMU_INTERFACES = {
    "PneumaticSuspensionOE": interface.pneumatic_interface(LAYOUTS["oe"]),
    "PneumaticSuspensionBalanced": interface.pneumatic_interface(LAYOUTS["balanced"]),
    "TruckMultibody": interface.truck_interface(),
}


@pytest.mark.parametrize("si, name, si_value, shown", [
    ("Pa", "psi", 70 * PSI, 70.0),
    ("m", "in", 3 * INCH, 3.0),
    ("N", "lbf", 5250 * LBF, 5250.0),
    ("rad", "deg", math.pi, 180.0),
    ("m/s2", "g", -0.15 * G, -0.15),
    ("kg", "lb", 28357.8 * POUND, 28357.8),
    ("kg", "g", 0.085, 85.0),
    ("kg/s", "g/s", 0.01, 10.0),
    ("K", "degF", 293.15, 68.0),
    ("K", "degF", 233.15, -40.0),   # -40 is the same in Celsius and Fahrenheit
])
def test_display_units_convert_both_ways(si, name, si_value, shown):
    unit = display_unit(si, name)
    assert unit.from_si(si_value) == pytest.approx(shown, rel=1e-12, abs=1e-12)
    assert unit.to_si(shown) == pytest.approx(si_value, rel=1e-12)


def test_an_unknown_display_unit_is_named():
    with pytest.raises(KeyError, match="'bar' is not a display unit of 'Pa'"):
        display_unit("Pa", "bar")


def test_every_interface_variable_has_a_valid_display_unit():
    tables = list(FMU_INTERFACES.values()) + [
        interface.airspring_bench_interface(), interface.valve_bench_interface(),
        interface.master_interface()]
    for table in tables:
        for var in table.variables:
            shown = var.display_unit  # raises KeyError for a name its SI unit does not have
            if var.unit in DISPLAY_UNITS:
                assert shown is not None, (table.kind, var.name)


@pytest.mark.parametrize("name", list(FMU_INTERFACES))
def test_fmu_display_units_are_the_interface_tables(fmus, name):
    md, _ = unpacked(fmus[name])
    definitions = {u.name: {d.name: d for d in u.displayUnits} for u in md.unitDefinitions}
    table = FMU_INTERFACES[name]
    checked = 0
    for v in md.modelVariables:
        if v.causality not in ("input", "output"):
            continue
        shown = table[v.name].display_unit
        assert v.unit == table[v.name].unit
        if shown is None:
            assert v.displayUnit is None, v.name
            continue
        assert v.displayUnit == shown.name, v.name
        fmi = definitions[v.unit][shown.name]
        # FMI: display = factor * SI + offset
        assert fmi.factor * 1.0 + fmi.offset == pytest.approx(shown.from_si(1.0), rel=1e-15)
        checked += 1
    assert checked >= 12
    if name.startswith("Pneumatic"):
        assert {v.displayUnit for v in md.modelVariables if v.name.startswith("m_")} == {"g"}
        # A mass flow's value 1 kg/s shows as 1000 g/s.
        assert definitions["kg/s"]["g/s"].factor == pytest.approx(1000.0, rel=1e-15)


def test_results_show_each_signal_in_its_table_unit():
    t = np.array([0.0, 1.0])
    result = SimulationResult.from_columns(t, {
        "truck.roll": np.radians([0.0, 2.0]),
        "pneumatics.p_ml": [101325.0 + 70 * PSI] * 2,
        "pneumatics.m_ml": [0.085, 0.086],
        "pneumatics.mdot_valve_left": [0.0, 0.01],
        "input.a_y": [0.0, -0.15 * G],
        "master.energy_residual": [0.0, 1.5],
    }, metadata={"layout": "balanced", "p_atm": 101325.0})
    expected = {"truck.roll": ([0.0, 2.0], "deg"), "pneumatics.p_ml": ([70.0, 70.0], "psig"),
                "pneumatics.m_ml": ([85.0, 86.0], "g"),
                "pneumatics.mdot_valve_left": ([0.0, 10.0], "g/s"),
                "input.a_y": ([0.0, -0.15], "g"), "master.energy_residual": ([0.0, 1.5], "J")}
    for name, (values, unit) in expected.items():
        shown, shown_unit = result.in_display_units(name)
        np.testing.assert_allclose(shown, values, rtol=1e-12, atol=1e-12)
        assert shown_unit == unit, name


def test_a_valve_of_the_other_layout_is_still_found():
    """An OE result's single valve is found even when the metadata names no layout."""
    var = interface.find("pneumatics.mdot_valve")
    assert var is not None and var.unit == "kg/s"
    assert interface.find("pneumatics.no_such_signal") is None


def test_plot_labels_the_axis_with_the_display_unit():
    import matplotlib
    matplotlib.use("Agg")
    result = SimulationResult.from_columns(np.array([0.0, 1.0]), {
        "truck.roll": [0.0, 0.01], "truck.pitch": [0.0, 0.02]})
    ax = result.plot("truck.roll", "truck.pitch")
    assert ax.get_ylabel() == "[deg]"
    np.testing.assert_allclose(ax.get_lines()[1].get_ydata(), np.degrees([0.0, 0.02]))


def test_params_show_masses_in_pounds_and_temperatures_in_fahrenheit():
    from pneumaroll.orchestrator.cli.params import rows
    by_name = {r["name"]: r for r in rows("balanced")}
    m = by_name["truck.m"]
    assert m["display_unit"] == "lb"
    # The sprung mass is given by its weight, 28357.8 lbf: in pounds of mass the same number,
    # to the 1e-6 by which the paper's SI weight (126141.885 N) rounds it.
    assert m["default_display"] == pytest.approx(28357.8, rel=2e-6)
    T0 = by_name["pneumatics.T0"]
    assert (T0["display_unit"], T0["default_display"]) == ("degF", pytest.approx(68.0, rel=1e-12))
