"""The semitrailer's roll plane and its tandem's pneumatics in a run of the combination,
coupled one way (docs/model.md 11.6): the vehicle file names its layout, the tractor's results
are the run's without it to the bit, the coupled semitrailer lifts off at its roll plane's
threshold where the fifth wheel carries no roll moment, and the per-unit key figures."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pneumaroll.constants import G
from pneumaroll.orchestrator.engine.single_run import run
from pneumaroll.orchestrator.engine.trailer_coupling import fifth_wheel_height
from pneumaroll.orchestrator.inputs.vehicles import VehicleError, load_vehicle
from pneumaroll.orchestrator.report.summary import evaluate
from pneumaroll.semitrailer_parameters import SemitrailerParams

BUILTIN = load_vehicle("tractor-semitrailer")


def _vehicle_file(tmp_path, name, layout='layout = "trailer_cross"\n', extra=""):
    """The built-in combination with the semitrailer's ``layout`` line and ``extra``
    parameters of its unit."""
    text = Path(BUILTIN.source).read_text()
    text = text.replace('name = "tractor-semitrailer"', f'name = "{name}"')
    text = text.replace('layout = "trailer_cross"', layout.rstrip("\n"))
    path = tmp_path / f"{name}.toml"
    path.write_text(text + extra)
    return path


def test_the_combination_names_its_trailer_layout_and_roll_plane_parameters(tmp_path):
    assert BUILTIN.trailer.layout == "trailer_cross" and BUILTIN.trailer_roll_plane
    assert BUILTIN.semitrailer_parameters() == SemitrailerParams()
    higher = load_vehicle(_vehicle_file(tmp_path, "higher", extra='h_cg = "2.2 m"\n'))
    assert higher.semitrailer_parameters().h_cg == pytest.approx(2.2)
    assert "h_cg" not in higher.yaw_start(__import__("pneumaroll").TruckParams())
    yaw_only = load_vehicle(_vehicle_file(tmp_path, "yaw-only", layout=""))
    assert yaw_only.yaw_plane and not yaw_only.trailer_roll_plane


@pytest.mark.parametrize("layout, extra, message", [
    ('layout = "oe"', "", "a semitrailer's layout is a trailer layout (trailer_cross, "
                          "trailer_per_side) or a layout file"),
    ('layout = "trailer_crosss"', "", "did you mean 'trailer_cross'"),
    ('layout = "trailer_cross"', 'h_cg = "0.8 m"\n', "must lie above the roll axis"),
    ('layout = "trailer_cross"', 'lash_fifth_wheel = "2 kg"\n', "lash_fifth_wheel"),
])
def test_a_bad_semitrailer_unit_is_refused_in_one_line(tmp_path, layout, extra, message):
    path = _vehicle_file(tmp_path, "bad", layout=layout, extra=extra)
    text = path.read_text()
    with pytest.raises(VehicleError) as caught:
        load_vehicle(path)
    assert message in str(caught.value) and str(path) in str(caught.value)
    assert "\n" not in str(caught.value) and path.read_text() == text


def test_the_fifth_wheel_rises_with_the_pitch_behind_the_cg():
    # pitch > 0 lowers the front: a point 1.15 m behind the CG rises by 1.15 theta
    assert fifth_wheel_height(0.01, 0.002, 1.1478) == pytest.approx(0.01 + 1.1478 * 0.002)


def test_the_tractor_is_the_run_without_the_semitrailers_roll_plane_bit_for_bit(fmus, tmp_path):
    yaw_only = _vehicle_file(tmp_path, "yaw-only", layout="")
    kw = {"stop_time": 6.0}
    plain = run("ramp-steer", "oe", vehicle=yaw_only, **kw)
    coupled = run("ramp-steer", "oe", vehicle="tractor-semitrailer", **kw)
    assert plain.success and coupled.success
    names, more = plain.data.dtype.names, coupled.data.dtype.names
    assert more[:len(names)] == names
    assert {n.split(".")[0] for n in more[len(names):]} == {
        "semitrailer", "trailer_pneumatics", "input"}
    for name in names:
        assert np.array_equal(plain[name], coupled[name]), name
    # Its a_y is the yaw plane's at every point; its airsprings' forces are its pneumatics'.
    assert np.array_equal(coupled["input.a_y_trailer"], coupled["yaw.a_y_trailer"])
    assert coupled["trailer_pneumatics.F_ml"][0] == pytest.approx(
        SemitrailerParams().airspring_load, rel=1e-6)
    assert coupled.metadata["semitrailer"] == {"layout": "trailer_cross", "coupling": "one way",
                                               "rolled_over_at": None}


@pytest.mark.parametrize("layout, threshold", [("trailer_cross", 0.2848),
                                               ("trailer_per_side", 0.3294)])
def test_without_roll_moment_the_coupled_semitrailer_lifts_at_its_roll_plane_threshold(
        fmus, tmp_path, layout, threshold):
    """docs/model.md 11.4: the semitrailer alone on its tandem and pneumatics, the plate held,
    no roll moment at the fifth wheel, lifts a wheel at 0.2848 g (cross-connected) and
    0.3294 g (per side) of a 0.01 g/s ramp.  Coupled in the ramp-steer (about 0.008 g/s, its
    a_y the yaw plane's, the plate moving with the tractor), the fifth wheel's roll stiffness
    set to 0, it lifts there within 0.005 g (measured 0.2887 and 0.3312 g: the plate rising
    with the tractor and the slower ramp, docs/model.md 11.6), before any tractor wheel."""
    path = _vehicle_file(tmp_path, "no-moment", layout=f'layout = "{layout}"',
                         extra="k_roll_fifth_wheel = 0.0\n")
    result = run("ramp-steer", "oe", vehicle=path, stop_time=48.0 if threshold < 0.3 else 53.0)
    figures, _ = evaluate(result)
    assert figures["semitrailer_first_lift_off_g"] == pytest.approx(threshold, abs=5e-3)
    assert figures["first_lift_off_at"].startswith("semitrailer")
    moment = result["semitrailer.M_fifth_wheel"]
    assert np.all(moment[np.isfinite(moment)] == 0.0)
    if layout == "trailer_cross":  # rolled over on its own: no longer stepped, NaN after
        rolled = result.metadata["semitrailer"]["rolled_over_at"]
        assert figures["semitrailer_rollover_threshold_g"] == pytest.approx(0.2903, abs=5e-4)
        after = result.time > rolled + 0.05
        assert after.any() and np.all(np.isnan(result["semitrailer.roll"][after]))
        assert not np.isnan(result["semitrailer.roll"][~after]).any()
        assert figures["first_rollover_unit"] == "semitrailer"


def test_the_default_fifth_wheel_carries_the_roll_beyond_its_lash(fmus):
    """With the default fifth wheel the recorded moment is the lash's law of the recorded
    rolls, ``k (phi - roll_tractor -+ lambda / 2)`` outside the lash, 0 inside (docs/model.md
    11.2), and it engages in the ramp-steer: the semitrailer leans on the tractor."""
    result = run("ramp-steer", "oe", vehicle="tractor-semitrailer", stop_time=40.0)
    p = SemitrailerParams()
    delta = result["semitrailer.roll"] - result["truck.roll"]
    half = p.lash_fifth_wheel / 2
    law = p.k_roll_fifth_wheel * (np.maximum(delta - half, 0.0) + np.minimum(delta + half, 0.0))
    assert np.allclose(result["semitrailer.M_fifth_wheel"], law, rtol=1e-9, atol=1e-6)
    assert np.min(result["semitrailer.M_fifth_wheel"]) < -1e4  # engaged: a right-hand turn


def test_the_monolithic_reference_refuses_the_semitrailers_roll_plane_in_one_line():
    from pneumaroll.errors import UserError
    with pytest.raises(UserError) as caught:
        run("tilt-table", "oe", vehicle="tractor-semitrailer", algorithm="monolithic")
    assert "has no semitrailer roll plane" in str(caught.value)
    assert "\n" not in str(caught.value)


def test_no_connection_goes_back_to_the_truck_and_each_names_a_variable():
    from pneumaroll.interface import (pneumatic_interface, semitrailer_interface,
                                      truck_interface, yaw_plane_interface)
    from pneumaroll.layout import CLOSED
    from pneumaroll.orchestrator.engine.trailer_coupling import CONNECTIONS
    tables = {"truck": truck_interface(), "semitrailer": semitrailer_interface(),
              "yaw": yaw_plane_interface(), "trailer_pneumatics": pneumatic_interface(CLOSED)}
    for source, target in CONNECTIONS:
        assert not target.startswith("truck.")
        for path in (source, target):
            unit, name = path.split(".", 1)
            assert name in [v.name for v in tables[unit].variables], path
