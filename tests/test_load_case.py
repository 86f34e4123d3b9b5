"""The load case: a changed sprung mass re-levels the truck (docs/model.md, load case)."""
import pytest

from pneumaroll.constants import G
from pneumaroll.orchestrator.inputs.overrides import resolve
from pneumaroll.parameters import PneumaticParams, TruckParams

M0 = TruckParams().m


@pytest.mark.parametrize("factor", [0.8, 1.0, 1.35])
def test_a_new_payload_is_carried_at_design_height(factor):
    """Vertical and pitch equilibrium of the sprung mass at its new weight: the four drive
    airsprings and the two front springs carry m g, the airsprings at the pressure that gives
    that load with the design-height area."""
    truck, pneu, truck_start, pneu_start = resolve("oe", {"truck.m": factor * M0})
    carried = 4 * truck.F0 + 2 * truck.front_static_load
    assert carried == pytest.approx(factor * M0 * G, rel=1e-12)
    assert truck.F0 == pytest.approx(pneu.p0_gauge * pneu.A0, rel=1e-12)
    assert pneu_start["p0_gauge"] == pneu.p0_gauge and truck_start["F0"] == truck.F0  # to the FMUs
    # The paper's 70 psig carries its own sprung mass to within 0.1 % (70.04 psig).
    if factor == 1.0:
        assert pneu.p0_gauge == pytest.approx(PneumaticParams().p0_gauge, rel=1e-3)


def test_the_load_case_follows_the_geometry_and_area():
    truck, pneu, _, _ = resolve("balanced", {"truck.m": M0, "truck.a": 5.0,
                                             "pneumatics.A0": "80 in2"})
    assert 4 * truck.F0 + 2 * truck.F0 * (truck.b1 + truck.b2) / 5.0 == pytest.approx(M0 * G)
    assert pneu.p0_gauge * pneu.A0 == pytest.approx(truck.F0)


@pytest.mark.parametrize("explicit", [{"pneumatics.p0_gauge": "60 psi"}, {"truck.F0": 20000.0}])
def test_an_explicit_static_state_is_kept(explicit):
    truck, pneu, _, _ = resolve("oe", {"truck.m": 1.3 * M0, **explicit})
    if "truck.F0" in explicit:
        assert truck.F0 == 20000.0 and pneu.p0_gauge == PneumaticParams().p0_gauge
    else:
        assert pneu.p0_gauge == pytest.approx(60 * 6894.757293168, rel=1e-9)


def test_a_truck_parameter_typo_gets_a_hint():
    from pneumaroll.parameters import ParameterError
    with pytest.raises(ParameterError, match="did you mean 'truck.m'"):
        resolve("oe", {"truck.mm": 1.0})


# ------------------------------------------------------------------ a payload
def test_a_payload_is_combined_by_hand_with_the_parallel_axis_theorem():
    """Mass added, CG height mass-weighted, roll inertia about the roll axis: the body's, the
    payload's own and the payload's m h^2 (docs/model.md, "Payload")."""
    body = TruckParams()
    loaded = body.with_payload(3000.0, 1.8, roll_inertia=2000.0)
    # by hand: 12862.9 + 3000; (12862.9 * 1.0 + 3000 * 1.8) / 15862.9; 17855.7 + 2000 + 3000 * 1.8^2
    assert loaded.m == pytest.approx(15862.892527, rel=1e-9)
    assert loaded.r_phi == pytest.approx(18262.892527 / 15862.892527, rel=1e-9)
    assert loaded.I_r == pytest.approx(17855.7 + 2000.0 + 9720.0, rel=1e-12)
    assert (loaded.I_p, loaded.r_theta, loaded.a) == (body.I_p, body.r_theta, body.a)
    # Without its own inertia: the body's radius of gyration about its own CG, k^2 = I_r/m - r^2.
    k2 = 17855.7 / body.m - 1.0
    assert body.with_payload(3000.0, 1.8).I_r == pytest.approx(17855.7 + 3000 * k2 + 9720.0, rel=1e-12)


def test_a_payload_gives_the_same_inertia_about_the_roll_axis_in_either_reading():
    """With truck.roll_inertia_about_cg the body's I_r is about its CG: the payload is combined
    about the new CG (parallel axis twice), and the inertia the roll equation turns
    (roll_inertia, about the roll axis) is the sum of both masses' about the roll axis."""
    import dataclasses
    axis = TruckParams()
    cg = dataclasses.replace(axis, roll_inertia_about_cg=True,
                             I_r=axis.I_r - axis.m * axis.r_phi ** 2)  # the same body
    assert cg.roll_inertia == pytest.approx(axis.roll_inertia, rel=1e-12)
    for own in (2000.0, None):
        a, c = axis.with_payload(3000.0, 1.8, own), cg.with_payload(3000.0, 1.8, own)
        assert (c.m, c.r_phi) == (a.m, a.r_phi)
        assert c.roll_inertia == pytest.approx(a.roll_inertia, rel=1e-12)
        by_hand = axis.I_r + (own if own is not None else 3000.0 * (axis.I_r / axis.m - 1.0)) + 3000.0 * 1.8 ** 2
        assert c.roll_inertia == pytest.approx(by_hand, rel=1e-12)


def test_a_payload_from_the_command_line_names_re_levels_the_truck():
    truck, pneu, truck_start, _ = resolve("oe", {"payload.mass": "3000 kg",
                                                 "payload.cg_height": "1.8 m",
                                                 "payload.roll_inertia": 2000.0})
    expected = TruckParams().with_payload(3000.0, 1.8, 2000.0)
    assert (truck.m, truck.r_phi, truck.I_r) == (expected.m, expected.r_phi, expected.I_r)
    assert {k: truck_start[k] for k in ("m", "r_phi", "I_r")} == {
        "m": expected.m, "r_phi": expected.r_phi, "I_r": expected.I_r}  # to the FMU
    assert not any(k.startswith("payload") for k in truck_start)
    assert 4 * truck.F0 + 2 * truck.front_static_load == pytest.approx(expected.m * G, rel=1e-12)


@pytest.mark.parametrize("overrides, message", [
    ({"payload.mass": 3000.0}, "a payload needs payload.cg_height"),
    ({"payload.mas": 3000.0}, "did you mean 'payload.mass'"),
    ({"payload.mass": 3e6, "payload.cg_height": 1.8}, r"payload.mass = 3e\+06 kg is outside 0-40000 kg"),
])
def test_a_payload_without_its_height_or_with_a_slip_is_refused(overrides, message):
    from pneumaroll.parameters import ParameterError
    from pneumaroll.errors import UserError
    with pytest.raises((ParameterError, UserError), match=message):
        resolve("oe", overrides)


def test_a_changed_sprung_mass_alone_says_what_it_keeps(caplog):
    with caplog.at_level("WARNING", logger="pneumaroll.parameters"):
        resolve("oe", {"truck.m": "16722 kg"})
        resolve("balanced", {"truck.m": "16722 kg"})  # the same note: logged once
        resolve("oe", {"truck.m": "16722 kg", "truck.I_r": 23000.0, "truck.r_phi": 1.1})
    notes = [r.getMessage() for r in caplog.records if r.name == "pneumaroll.parameters"]
    assert notes == ["truck.m = 16722 kg keeps truck.I_r = 17855.7 kg.m2 and truck.r_phi = 1 m "
                     "(the CG height) as they are; a payload (payload.mass, payload.cg_height) "
                     "moves them with the mass"]


def test_a_run_with_a_payload_uses_the_combined_values(fmus):
    """The same run as with the combined m, r_phi and I_r set by hand, to the bit, and not the
    run of the mass alone."""
    from pneumaroll.orchestrator import run
    fmu_dir = str(next(iter(fmus.values())).parent)
    loaded = TruckParams().with_payload(4000.0, 1.6)
    common = dict(stop_time=2.5, fmu_dir=fmu_dir)
    with_payload = run("cornering", "oe", overrides={"payload.mass": 4000.0,
                                                     "payload.cg_height": 1.6}, **common)
    by_hand = run("cornering", "oe", overrides={"truck.m": loaded.m, "truck.r_phi": loaded.r_phi,
                                                "truck.I_r": loaded.I_r}, **common)
    mass_only = run("cornering", "oe", overrides={"truck.m": loaded.m}, **common)
    assert with_payload.success and by_hand.success
    assert with_payload.metadata["parameters"]["truck"]["I_r"] == loaded.I_r
    assert (with_payload["truck.roll"] == by_hand["truck.roll"]).all()
    # The higher CG rolls the truck further than the mass alone (4 % at 2.5 s).
    assert abs(with_payload["truck.roll"]).max() > 1.02 * abs(mass_only["truck.roll"]).max()
