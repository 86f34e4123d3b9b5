"""Layout files: the built-in layouts are files read like a user's, and every malformed file
gets one line naming the element (docs/cli.md, "Layout files")."""
from __future__ import annotations

import pytest

from pneumaroll.layout import BALANCED, BUILTIN_DIR, BUILTIN_NAMES, OE, LayoutError, get_layout, \
    layout_from_sections
from pneumaroll.parameters import ParameterError, PneumaticParams
from pneumaroll.orchestrator.inputs.layout_files import (
    LayoutFileError, MAX_BYTES, layout_digest, read_layout, resolve_layout, safe_stem)

GOOD = BUILTIN_DIR.joinpath("balanced.toml").read_text()


def test_a_builtin_file_read_as_a_users_is_the_builtin_layout():
    """One reader: each built-in file (SI numbers) read by the unit-aware reader of a user's
    file is the physics' layout to the last bit, and so is the same file written in units."""
    assert BUILTIN_NAMES == ("oe", "balanced")  # the baseline first (compare, sweeps)
    for name in BUILTIN_NAMES:
        assert read_layout(BUILTIN_DIR / f"{name}.toml") == get_layout(name)
    with_units = GOOD.replace("dead_band = 0.004", 'dead_band = "4 mm"').replace(
        "hose_diameter = 0.01016", 'hose_diameter = "10.16 mm"').replace(
        "length = 1.5", 'length = "1500 mm"')
    assert _read(with_units) == BALANCED
    assert BALANCED.defaults == {"dead_band": 0.004, "hose_diameter": 0.01016}
    assert [h.length for h in OE.hoses] == [0.5, 1.4, 2.0, 1.4]


def test_the_physics_reads_si_numbers_only():
    """A unit or an unknown key in a document the physics reads itself is refused, not
    misread or dropped; an integer is the same float (the same layout and digest)."""
    import tomllib
    doc = tomllib.loads(GOOD)
    with pytest.raises(LayoutError, match="hose 'valve_left-ml': length = '1.5 m' is not a number"):
        layout_from_sections({**doc, "hoses": [{**doc["hoses"][0], "length": "1.5 m"}]})
    with pytest.raises(LayoutError, match="valve 'valve_left': unknown key 'sensr'"):
        layout_from_sections({**doc, "valves": [{"name": "valve_left", "sensr": "ml"}]})
    whole = tomllib.loads(BUILTIN_DIR.joinpath("oe.toml").read_text().replace(
        "length = 2.0", "length = 2"))
    assert layout_from_sections(whole) == OE
    assert layout_digest(layout_from_sections(whole)) == layout_digest(OE)


def test_a_layout_is_a_name_a_file_or_a_layout(tmp_path):
    path = tmp_path / "copy.toml"
    path.write_text(GOOD.replace('name = "balanced"', 'name = "copy"'))
    layout = resolve_layout(str(path))
    assert layout.name == "copy" and layout.hoses == BALANCED.hoses
    assert resolve_layout(path) == layout
    assert resolve_layout(OE) is OE
    assert resolve_layout("oe") == OE
    with pytest.raises(LayoutFileError, match="did you mean 'balanced'"):
        resolve_layout("balance")


def test_units_are_converted():
    text = GOOD.replace('length = 1.5', 'length = "59.055 in"', 1)
    layout = _read(text)
    assert layout.hoses[0].length == pytest.approx(1.5, rel=1e-5)


@pytest.mark.parametrize("edit, message", [
    (("[[junctions]]", "[[junction]]"), "unknown key 'junction'.*did you mean 'junctions'"),
    (('sensor = "ml"', 'sensr = "ml"'), "valve 'valve_left': unknown key 'sensr'.*did you mean 'sensor'"),
    (('b = "rl"', 'b = "rll"'), "hose 'valve_left-rl': end b on unknown node 'rll'; did you mean 'rl'"),
    (('port = "valve_left.A"', 'port = "valve_lft.A"'), "valve 'valve_left': port on unknown node"),
    (('sensor = "mr"', 'sensor = "valve_right.A"'), "valve 'valve_right': senses 'valve_right.A', which is not an airspring"),
    (('length = 1.5', 'length = "-1.5 m"'), "hose 'valve_left-ml': length must be > 0"),
    (('length = 1.5', 'length = "1.5 kg"'), "hose 'valve_left-ml': length"),
    (('length = 1.5', 'length = "1.5 parsnips"'), "hose 'valve_left-ml': length"),
    (('dead_band = 0.004', 'dead_bnd = 0.004'), "unknown pneumatics parameter 'dead_bnd'; did you mean 'dead_band'"),
    (('dead_band = 0.004', 'dead_band = -0.004'), "dead_band"),
    (('name = "valve_right-rr"', 'name = "valve_left-ml"'), "hose 'valve_left-ml': the name is already taken"),
    (('name = "valve_left"\n', 'name = "ml"\n'), "valve 'ml': the name is already taken by a airspring"),
    (('name = "balanced"', 'name = "../../etc"'), "name '../../etc' must start with a letter"),
    (('a = "valve_right.A"\nb = "rr"', 'a = "tank"\nb = "rr"'), "node 'rr' has no static solution"),
    # the right valve fed by a hose to the left side only: rr hangs on nothing
    (('a = "valve_right.A"\nb = "rr"', 'a = "rl"\nb = "mr"'), "valve 'valve_right'|airspring 'rr': no valve can reach it"),
    (('sensor = "mr"', 'sensor = "ml"'), "valve 'valve_right': senses 'ml', which it does not feed"),
    (('name = "balanced"', 'name = 3'), "name 3 must start"),
    (("[[hoses]]", "[hoses]"), "unknown key|must be an array|Cannot"),
    (('length = 1.5', 'length = "1.5 m'), "copy.toml"),
])
def test_each_malformed_file_is_one_line_naming_the_element(tmp_path, edit, message):
    text = GOOD.replace(*edit, 1) if edit[0] != 'sensor = "mr"' else GOOD.replace(*edit)
    with pytest.raises(LayoutFileError, match=message) as info:
        _read(text, tmp_path)
    assert "\n" not in str(info.value)
    assert str(info.value).startswith(str(tmp_path))


def test_an_oversized_file_is_refused_before_parsing(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text(GOOD + "#" * MAX_BYTES)
    with pytest.raises(LayoutFileError, match="at most"):
        read_layout(path)


def test_the_digest_follows_the_content_only():
    assert layout_digest(OE) == layout_digest(read_layout(BUILTIN_DIR / "oe.toml"))
    assert layout_digest(OE) != layout_digest(BALANCED)
    assert safe_stem("a/../b c") == "a____b_c"
    assert safe_stem("..") == "layout"


def _read(text, tmp_path=None):
    import tempfile
    from pathlib import Path
    folder = Path(tmp_path or tempfile.mkdtemp())
    path = folder / "copy.toml"
    path.write_text(text)
    return read_layout(path)


# -- each element its own values (examples/layouts/cross_member.toml) -----------------------
def _cross_member_text():
    from conftest import EXAMPLE_LAYOUT
    return EXAMPLE_LAYOUT.with_name("cross_member.toml").read_text()


def test_the_cross_member_example_reads_with_its_own_values(tmp_path):
    layout = _read(_cross_member_text(), tmp_path)
    valve = layout.valves[0]
    assert valve.sensors == ("ml", "mr") and valve.dead_band == 0.005
    assert valve.x_ramp == pytest.approx(0.015) and valve.area_supply is None
    assert [h.delay for h in layout.hoses] == [None, None, True, True]
    assert [n.volume for n in layout.nodes if n.kind == "airspring"] == [0.0, 0.0, 0.014, 0.014]
    text = _cross_member_text().replace("delay = true", 'delay = "20 ms"', 1)
    assert _read(text, tmp_path).hoses[2].delay == pytest.approx(0.02)
    text = _cross_member_text().replace("delay = true", "delay = false", 1)
    assert _read(text, tmp_path).hoses[2].delay is False


@pytest.mark.parametrize("edit, message", [
    (('sensor = ["ml", "mr"]', 'sensor = ["ml", "ml"]'), "valve 'cross': sensor is one airspring or a pair of two different"),
    (('sensor = ["ml", "mr"]', 'sensor = ["ml", "mr", "rl"]'), "valve 'cross': sensor is one airspring or a pair"),
    (('sensor = ["ml", "mr"]', 'sensor = []'), "valve 'cross': sensor is one airspring or a pair"),
    (('sensor = ["ml", "mr"]', 'sensor = ["ml", "m_r"]'), "valve 'cross': senses 'm_r', which is not an airspring.*did you mean 'mr'"),
    (('dead_band = "5 mm"', 'dead_band = "-5 mm"'), "valve 'cross': dead_band must be >= 0"),
    (('x_ramp = "15 mm"', 'x_ramp = "15 kg"'), "valve 'cross': x_ramp"),
    (('x_ramp = "15 mm"', 'area_suply = "5 mm2"'), "valve 'cross': unknown key 'area_suply'.*did you mean 'area_supply'"),
    (('x_ramp = "15 mm"', 'area_exhaust = "0 mm2"'), "valve 'cross': area_exhaust must be > 0"),
    (('x_ramp = "15 mm"', 'tau_valve = "0 s"'), "valve 'cross': tau_valve must be > 0"),
    (('x_ramp = "15 mm"', 'tau_valve = "30 mm"'), "valve 'cross': tau_valve"),
    (("delay = true", 'delay = "20 kg"'), "hose 'ml-rl': delay"),
    (("delay = true", 'delay = "-20 ms"'), "hose 'ml-rl': delay must be > 0"),
    (("delay = true", 'delay = "soon"'), "hose 'ml-rl': delay"),
    (('length = "1.0 m"', 'length = "1.0 m"\ndelay = true'), "hose 'valve-ml': a delay needs an airspring or volume at both ends"),
    (('name = "rl"', 'name = "rll"'), "airspring 'rll': airsprings are the corners.*did you mean 'rl'"),
    (('name = "rl"', 'name = "rr"'), "airspring 'rr': given twice"),
    (('volume = "14 L"', 'volme = "14 L"'), "airspring 'rl': unknown key 'volme'.*did you mean 'volume'"),
    (('volume = "14 L"', 'volume = "14 m"'), "airspring 'rl': volume"),
])
def test_each_malformed_own_value_is_one_line_naming_the_element(tmp_path, edit, message):
    text = _cross_member_text().replace(*edit, 1)
    assert text != _cross_member_text()
    with pytest.raises(LayoutFileError, match=message) as info:
        _read(text, tmp_path)
    assert "\n" not in str(info.value)


def test_a_valve_must_feed_one_of_the_pair_it_senses(tmp_path):
    text = GOOD.replace('sensor = "mr"', 'sensor = ["ml", "rl"]')
    with pytest.raises(LayoutFileError, match="valve 'valve_right': senses 'ml' and 'rl', which "
                                              "it does not feed"):
        _read(text, tmp_path)
    layout = _read(GOOD.replace('sensor = "mr"', 'sensor = ["mr", "ml"]'), tmp_path)
    assert layout.valves[1].sensors == ("mr", "ml")


def test_docs_show_the_cross_member_example_as_shipped():
    from conftest import EXAMPLE_LAYOUT
    docs = EXAMPLE_LAYOUT.parents[2] / "docs" / "cli.md"
    assert f"```toml\n{_cross_member_text()}```" in docs.read_text()


def test_an_element_s_own_values_are_set_by_name_and_swept(tmp_path):
    """``pneumatics.dead_band_cross`` (with units) is a parameter of the cross_member layout:
    an override, and an axis of a sweep over the file (a misspelt one gets the closest name)."""
    from pneumaroll.orchestrator.inputs.overrides import resolve
    from pneumaroll.orchestrator.sweep.spec import SweepError, load_spec
    (tmp_path / "cross_member.toml").write_text(_cross_member_text())
    layout = read_layout(tmp_path / "cross_member.toml")
    _, pneu, _, _ = resolve("cross_member", {"pneumatics.dead_band_cross": "4 mm",
                                             "pneumatics.dead_band": "7 mm"}, layout=layout)
    assert pneu.dead_band_cross == pytest.approx(0.004) and pneu.dead_band == pytest.approx(0.007)
    spec = tmp_path / "spec.toml"
    spec.write_text('scenario = "cornering"\nlayouts = ["cross_member.toml"]\n[parameters]\n'
                    '"pneumatics.dead_band_cross" = ["4 mm", "6 mm"]\n'
                    '"pneumatics.V0_rl" = {start = "12 L", stop = "16 L", num = 2}\n')
    cases = load_spec(spec).cases
    assert [c.values["pneumatics.dead_band_cross"] for c in cases] == pytest.approx(
        [0.004, 0.004, 0.006, 0.006])
    assert [c.values["pneumatics.V0_rl"] for c in cases] == pytest.approx([0.012, 0.016] * 2)
    spec.write_text(spec.read_text().replace('"pneumatics.dead_band_cross"',
                                             '"pneumatics.dead_band_cros"'))
    with pytest.raises(SweepError, match="did you mean 'pneumatics.dead_band_cross'"):
        load_spec(spec)


def test_own_values_must_make_a_network_with_the_layout_s_defaults(tmp_path):
    """One valve with a spool lag of its own and the other without (the layout's tau_valve 0)
    is refused when the file is read (its FMU could not be built); the layout's own
    ``tau_valve`` makes it whole.  Error-controlled sub-steps with a delayed hose are refused
    for a run in one line too."""
    from pneumaroll.orchestrator.inputs.overrides import resolve
    text = GOOD.replace('sensor = "ml"', 'sensor = "ml"\ntau_valve = "30 ms"')
    with pytest.raises(LayoutFileError, match="valve 'valve_right' has no spool lag .* while "
                                              "valve 'valve_left' has one"):
        _read(text.replace('name = "balanced"', 'name = "lagged"'), tmp_path)
    whole = _read(text.replace('name = "balanced"', 'name = "lagged"')
                  .replace('[defaults]', '[defaults]\ntau_valve = "10 ms"'), tmp_path)
    assert PneumaticParams.for_layout(whole).tau_valve_valve_left == pytest.approx(0.03)
    cross = _read(_cross_member_text(), tmp_path)
    with pytest.raises(ParameterError, match="the hoses ml-rl, mr-rr have a transport delay"):
        resolve("cross_member", {"pneumatics.substep_tolerance": 1e-6}, layout=cross)
