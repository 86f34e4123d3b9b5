"""Values with units: converted by pint to the parameter's SI unit, refused in another dimension."""
from __future__ import annotations

import json

import pytest

from pneumaroll.orchestrator.cli import main
from pneumaroll.orchestrator.inputs.overrides import split_overrides
from pneumaroll.orchestrator.inputs.quantities import QuantityError, quantity
from pneumaroll.orchestrator.inputs.scenarios import from_dict
from pneumaroll.errors import UserError
from pneumaroll.parameters import Payload, PneumaticParams, TruckParams

INCH, PSI, G = 0.0254, 6894.757293168361, 9.80665


def one_line_error(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("text, unit, expected", [
    ("12.3 L", "m3", 0.0123),
    ("750 in3", "m3", 750 * INCH**3),
    ("3 in", "m", 3 * INCH),
    ("6 mm", "m", 0.006),
    ("70 psi", "Pa", 70 * PSI),
    ("0.02 /in", "1/m", 0.02 / INCH),
    ("97.4 lbf.s/in", "N.s/m", 97.4 * 4.4482216152605 / INCH),
    ("68 degF", "K", 293.15),
    ("5 deg", "rad", 5 * 3.141592653589793 / 180),
    ("1000 N.m/deg", "N.m/rad", 1000 * 180 / 3.141592653589793),
    ("-0.15 g", "m/s2", -0.15 * G),
    ("250 ms", "s", 0.25),
])
def test_units_convert_to_the_si_unit(text, unit, expected):
    assert quantity(text, "x", unit) == pytest.approx(expected, rel=1e-12)


def test_a_bare_number_is_si():
    assert quantity(3, "pneumatics.V0", "m3") == 3.0
    assert quantity("0.0123", "pneumatics.V0", "m3") == 0.0123


def test_gauge_units_only_for_gauge_parameters():
    truck, pneu = split_overrides({"pneumatics.p0_gauge": "70 psig"})
    assert pneu["p0_gauge"] == pytest.approx(70 * PSI, rel=1e-12)
    with pytest.raises(QuantityError, match="p_atm is absolute"):
        split_overrides({"pneumatics.p_atm": "14.7 psig"})
    with pytest.raises(QuantityError, match="gauge pressure"):
        split_overrides({"pneumatics.tank_pressure_gauge": "120 psia"})
    assert split_overrides({"pneumatics.p_atm": "14.7 psia"})[1]["p_atm"] == pytest.approx(14.7 * PSI)


@pytest.mark.parametrize("setting, message", [
    ("pneumatics.V0=3 psi",
     "pneumatics.V0: '3 psi' is a pressure; V0 is a volume (e.g. 0.0123 m3, 12.3 L, 750 in3)"),
    ("pneumatics.dead_band=8 deg", "pneumatics.dead_band: '8 deg' is an angle; dead_band is a length"),
    ("truck.r_phi=1.2 psi", "truck.r_phi: '1.2 psi' is a pressure; r_phi is a length"),
    ("pneumatics.n=3 deg", "pneumatics.n: '3 deg' is an angle; n is a dimensionless number"),
    ("truck.c_r=5 kg", "truck.c_r: '5 kg' is a mass; c_r is a damping"),
    ("pneumatics.V0=3 blorps", "unknown unit 'blorps'"),
    ("pneumatics.max_substep=1e-9", "max_substep must lie in [1e-06, 0.01] s"),
])
def test_cli_refuses_a_wrong_dimension_in_one_line(capsys, setting, message):
    line = one_line_error(capsys, ["run", "cornering", "--layout", "oe", "--set", setting])
    assert message in line


def test_scenario_amplitude_in_the_wrong_dimension_is_refused():
    doc = {"stop_time": 5.0,
           "inputs": {"a_y": {"type": "trapezoid", "amplitude": "-0.2 in", "t_on": 1, "t_off": 2}}}
    with pytest.raises(UserError, match=r"inputs.a_y.amplitude: '-0.2 in' is a length; amplitude is an acceleration"):
        from_dict(doc)
    doc["inputs"]["a_y"]["amplitude"] = "-0.2 g"
    doc["inputs"]["a_y"]["t_on"] = "1 in"
    with pytest.raises(UserError, match="t_on: '1 in' is a length; t_on is a time"):
        from_dict(doc)
    road = {"stop_time": 5.0, "inputs": {"z_r_ml": {"type": "half-sine", "height": "3 in", "t_start": 0.5, "duration": "60 ms"}}}
    bump = from_dict(road).inputs["z_r_ml"]
    assert (bump.height, bump.duration) == (pytest.approx(3 * INCH), pytest.approx(0.06))


def test_sweep_values_are_checked_for_their_dimension(tmp_path):
    from pneumaroll.orchestrator.sweep import SweepError
    from pneumaroll.orchestrator.sweep.spec import load_spec
    path = tmp_path / "spec.toml"
    path.write_text('scenario = "cornering"\nstop_time = 2.0\n[parameters]\n"pneumatics.V0" = ["3 psi"]\n')
    with pytest.raises(SweepError, match="V0 is a volume"):
        load_spec(path)
    path.write_text('scenario = "cornering"\nstop_time = 2.0\n[parameters]\n"scenario.a_y.amplitude" = ["-0.1 in"]\n')
    with pytest.raises(SweepError, match="amplitude is an acceleration"):
        load_spec(path)
    path.write_text('scenario = "cornering"\nstop_time = 2.0\n[parameters]\n"pneumatics.V0" = ["10 L", "750 in3"]\n')
    values = sorted(c.parameters["pneumatics.V0"] for c in load_spec(path).cases)
    assert values[0] == pytest.approx(0.01) and values[-1] == pytest.approx(750 * INCH**3)


def test_params_lists_every_parameter_of_both_fmus(capsys):
    from pneumaroll.orchestrator.inputs.vehicles import YAW_OVERRIDE_FIELDS
    assert main(["params", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    expected = ({f"truck.{n}" for n in TruckParams.names()}
                | {f"pneumatics.{n}" for lay in ("oe", "balanced")
                   for n in PneumaticParams.for_layout(lay).names()}
                | {f"payload.{n}" for n in Payload.names()}  # folded into the truck's
                | {f"yaw.{n}" for n in YAW_OVERRIDE_FIELDS})  # a steered vehicle's yaw plane
    assert set(rows) == expected
    # Every dimensioned parameter has a plausible range, with its reason.
    assert all(r["plausible_si"] and r["plausible_why"] for r in rows.values()
               if r["si_unit"] not in ("1", "-") and r["name"] != "pneumatics.max_substep")
    assert rows["pneumatics.dead_band"]["plausible_range"] == "0-200 mm"
    assert rows["pneumatics.T0"]["plausible_range"] == "-50 to 100 degC"
    v0 = rows["pneumatics.V0"]
    assert (v0["si_unit"], v0["display_unit"], v0["source"]) == ("m3", "in3", "assumed")
    assert v0["default_display"] == pytest.approx(0.01229 / INCH**3)
    assert rows["pneumatics.dead_band"]["default"] == {"oe": 0.008, "balanced": 0.004}
    assert rows["pneumatics.max_substep"]["valid_range"] == "[1e-06, 0.01]"
    assert rows["pneumatics.p0_gauge"]["source"] == "paper"
    assert all(r["description"] for r in rows.values())
    assert main(["params", "--layout", "balanced", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["pneumatics.hose_diameter"]["default"] == 0.01016
    assert main(["params"]) == 0
    assert "pneumatics.stroke_rebound" in capsys.readouterr().out
