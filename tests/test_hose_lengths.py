"""Hose lengths as parameters, one per hose of a layout (``pneumatics.hose_length_<hose>``):
what the hose law says a length changes, the FMU parameter, ``params`` and ``--set``."""
from __future__ import annotations

import math
import pickle

import pytest

import pneumaroll as P
from pneumaroll.layout import LAYOUTS
from pneumaroll.network import output_names
from pneumaroll.orchestrator.cli import main
from pneumaroll.orchestrator.cli.params import rows
from pneumaroll.parameters import hose_length_name

from fmu_host import Instance


def _laminar_state(network, corner, dp=2.0):
    """Static masses with ``dp`` [Pa] more pressure in ``corner``: a flow well inside the
    laminar range (Re far below the critical 2300) through the hoses there."""
    y = network.initial_state()
    i = P.CORNERS.index(corner)
    spring = network.springs[i]
    y[i] *= ((spring.p0 + dp) / spring.p0) ** (1.0 / spring.n)
    return y


@pytest.mark.parametrize("hose", [h.name for h in P.OE.hoses if "valve" not in h.name])
def test_a_longer_hose_carries_the_laminar_flow_the_law_gives(hose):
    """Laminar Hagen-Poiseuille flow, q = rho A D^2 / (32 mu L) (p1 - p2) (docs/model.md 2.3):
    twice the length, half the flow at the same pressures (the hose volume kept out of the
    nodes, so that the pressures are the same)."""
    base = P.PneumaticParams.for_layout("oe", lump_hose_volume=False)
    longer = base.replace(**{hose_length_name(hose): 2.0 * getattr(base, hose_length_name(hose))})
    k = [h.name for h in P.OE.hoses].index(hose)
    flows = []
    for params in (base, longer):
        net = P.PneumaticNetwork(P.OE, params)
        flows.append(net.evaluate(_laminar_state(net, P.OE.hoses[k].a), [0.0] * 4)["hose"][k])
    assert flows[0] != 0.0
    assert flows[1] / flows[0] == pytest.approx(0.5, rel=1e-9)


def test_a_longer_hose_adds_its_volume_to_the_nodes_it_joins():
    """With the hose volume lumped (the default), each end gets half of pi D^2 / 4 L."""
    base = P.PneumaticParams.for_layout("balanced")
    name = hose_length_name("valve_left-rl")
    longer = base.replace(**{name: getattr(base, name) + 1.0})
    before = P.PneumaticNetwork(P.BALANCED, base).dead_volumes
    after = P.PneumaticNetwork(P.BALANCED, longer).dead_volumes
    rl = P.CORNERS.index("rl")
    assert after[rl] - before[rl] == pytest.approx(0.125 * math.pi * base.hose_diameter ** 2,
                                                   rel=1e-9)
    assert [a for i, a in enumerate(after) if i != rl] == [
        b for i, b in enumerate(before) if i != rl]


@pytest.mark.parametrize("layout", ["oe", "balanced"])
def test_every_hose_has_a_length_parameter_defaulting_to_the_layout(layout):
    params = P.PneumaticParams.for_layout(layout)
    table = {row[0]: row for row in type(params).table()}
    for hose in LAYOUTS[layout].hoses:
        name, default, unit, description, assumed = table[hose_length_name(hose.name)]
        assert (default, unit, assumed) == (hose.length, "m", True)
        assert hose.name in description
    assert P.PneumaticNetwork(LAYOUTS[layout], params).hoses == P.PneumaticNetwork(
        LAYOUTS[layout]).hoses


def test_a_hose_length_must_be_positive():
    with pytest.raises(P.ParameterError, match="hose_length_ml_mr must be > 0"):
        P.PneumaticParams.for_layout("oe", hose_length_ml_mr=0.0)


def test_a_parameter_set_with_hose_lengths_pickles_by_value():
    """Sweep cases travel to Dask workers pickled."""
    params = P.PneumaticParams.for_layout("oe", hose_length_ml_mr=3.0)
    again = pickle.loads(pickle.dumps(params))
    assert again == params and type(again) is type(params) and again.hose_length_ml_mr == 3.0


def test_the_pneumatic_fmu_takes_a_hose_length_before_initialisation(fmus):
    """The FMU's parameter reaches the network: its outputs are the library's with that
    length (bit-identical: the same code), and differ from the default's."""
    params = P.PneumaticParams.for_layout("oe", hose_length_ml_mr=4.0)
    x = [0.03, -0.03, 0.03, -0.03]
    results = {}
    for label, pp, given in (("long", params, {"hose_length_ml_mr": 4.0}),
                             ("default", P.PneumaticParams.for_layout("oe"), {})):
        net = P.PneumaticNetwork(P.OE, pp)
        stepper = P.PneumaticStepper(net)
        inst = Instance(fmus["PneumaticSuspensionOE"], initialise=False)
        inst.initialise(params=given)
        inst.set(**dict(zip(("x_ml", "x_mr", "x_rl", "x_rr"), x)))
        for _ in range(50):
            inst.step(1e-3)
            stepper.step(1e-3, x, [0.0] * 4)
        expected = P.network.outputs(net, stepper.y, x, guess=stepper.junction_guess())
        results[label] = inst.get(output_names(net))
        assert results[label] == expected
    assert results["long"] != results["default"]


def test_params_lists_each_hose_length_with_its_unit():
    listed = {r["name"]: r for r in rows()}
    for layout in ("oe", "balanced"):
        for hose in LAYOUTS[layout].hoses:
            row = listed[f"pneumatics.{hose_length_name(hose.name)}"]
            assert (row["si_unit"], row["display_unit"], row["source"]) == ("m", "in", "assumed")
            assert row["default"] == {layout: hose.length}
    oe_only = {r["name"] for r in rows("oe")}
    assert "pneumatics.hose_length_ml_mr" in oe_only
    assert "pneumatics.hose_length_valve_left_ml" not in oe_only


def test_set_a_hose_length_with_a_unit_changes_the_run(tmp_path, capsys):
    """Through the FMUs (the default master): a longer crossover changes the peak roll."""
    peaks = []
    for label, extra in (("default", []), ("long", ["--set", "pneumatics.hose_length_ml_mr=120 in"])):
        out = tmp_path / label
        assert main(["run", "cornering", "--layout", "oe", "--stop-time", "3", "--no-plots",
                     "--out", str(out)] + extra) == 0
        summary = (out / "summary.json").read_text()
        peaks.append(__import__("json").loads(summary)["peak_roll_deg"])
    assert peaks[0] != peaks[1]


@pytest.mark.parametrize("given, closest", [
    ("pneumatics.hose_lenght=3 m", "pneumatics.hose_length_"),
    ("pneumatics.hose_length_valve_left_ml=3 m", "pneumatics.hose_length_valve_ml"),
])
def test_a_misspelt_or_foreign_hose_length_is_a_one_line_error(tmp_path, capsys, given, closest):
    """A name of no parameter of the layout (a typo, or another layout's hose) exits 2 with
    the closest name of this layout's parameters."""
    code = main(["run", "cornering", "--layout", "oe", "--set", given,
                 "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "unknown parameter" in err[0] and f"did you mean '{closest}" in err[0]
    assert not (tmp_path / "out").exists()
