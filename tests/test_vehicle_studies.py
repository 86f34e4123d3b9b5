"""``--vehicle`` beyond run and compare (docs/cli.md, "Vehicle files"): the steered
combination as one SSP package that libcosim and Ecos run as the pneumaroll master does, and
sweeps and design studies of a steered vehicle (their specs, case identities, a sweep's rows
against single runs)."""
from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from pneumaroll.orchestrator.engine.single_run import run
from pneumaroll.orchestrator.ssp.export import export_ssp
from pneumaroll.yaw_parameters import YawPlaneParams
from pneumaroll.yaw_plane import static_tire_loads

from ecos_host import ecos_values

H = 1e-3
T = 4.0
"""The lane change cut after its second peak (the steer's period ends at 3.5 s)."""
VEHICLE = "tractor-semitrailer"


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return Path(fmus["TruckMultibody"]).parent


@pytest.fixture(scope="module")
def package(fmu_dir, tmp_path_factory):
    return export_ssp("lane-change", "balanced", tmp_path_factory.mktemp("ssp") / "lc.ssp",
                      fmu_dir=fmu_dir, vehicle=VEHICLE)


@pytest.fixture(scope="module")
def master(fmu_dir):
    """The pneumaroll master on the package's step with the exchange generic masters use
    (held inputs, the truck's a_y and the loads of the step's start)."""
    result = run("lane-change", "balanced", vehicle=VEHICLE, step=H, stop_time=T,
                 extrapolation=0, exchange="standard", fmu_dir=fmu_dir)
    assert result.success, result.message
    return result


def _on_grid(result, per_step):
    """Values recorded after every step k (time (k+1) H) at the result's sample times."""
    k = np.rint(np.asarray(result.time) / H).astype(int)
    return np.asarray(per_step)[k[1:] - 1]


def test_the_package_holds_the_yaw_plane_and_its_connections(package):
    with zipfile.ZipFile(package) as z:
        ssd = z.read("SystemStructure.ssd").decode()
        yaw_set = z.read("resources/yaw.ssv").decode()
        names = z.namelist()
        player = zipfile.ZipFile(io.BytesIO(z.read("resources/ScenarioPlayer.fmu")))
        scenario = json.loads(player.read("resources/pneumaroll_scenario.json"))
    assert "resources/YawPlane.fmu" in names
    for start, end in [('startElement="scenario" startConnector="steer"', 'endElement="yaw"'),
                       ('startElement="yaw" startConnector="a_y_tractor"', 'endElement="truck"'),
                       ('startElement="truck" startConnector="F_tire_fl"', 'endElement="yaw"')]:
        assert f"{start} {end}" in ssd
    assert 'startConnector="a_y" endElement="truck"' not in ssd  # the yaw plane gives a_y
    assert set(scenario["inputs"]) == {"steer", "speed"}
    # The semitrailer's tire loads at rest (no roll plane gives them) and its parameters.
    values = {p.get("name"): p[0].get("value") for p in etree.fromstring(yaw_set.encode()).iter(
        "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}Parameter")}
    assert float(values["F_tire_t2r"]) == static_tire_loads(YawPlaneParams())[-1]
    assert float(values["trailer_mass"]) == 22680.0 and values["trailer"] == "true"


def test_libcosim_runs_the_combination_as_the_master_does(package, master):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(str(package))
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {who: {v.name.decode(): v.reference for v in ex.slave_variables(index[who])}
            for who in ("truck", "yaw")}
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    roll, trailer = [], []
    for _ in range(round(T / H)):
        assert ex.step()
        roll.append(observer.last_real_values(index["truck"], [refs["truck"]["roll"]])[0])
        trailer.append(observer.last_real_values(index["yaw"], [refs["yaw"]["a_y_trailer"]])[0])
    for theirs, ours in ((roll, master["truck.roll"]), (trailer, master["yaw.a_y_trailer"])):
        ours = np.asarray(ours)[1:]
        assert np.max(np.abs(_on_grid(master, theirs) - ours)) <= 1e-9 * np.max(np.abs(ours))


@pytest.mark.slow
def test_ecos_runs_the_combination_as_the_master_does(package, master):
    roll = ecos_values(H, round(T / H), ssp=package)
    ours = np.asarray(master["truck.roll"])[1:]
    assert np.max(np.abs(_on_grid(master, roll) - ours)) <= 1e-9 * np.max(np.abs(ours))


def test_pneumaroll_refuses_to_run_a_steered_package_in_one_line(package, tmp_path, capsys):
    from pneumaroll.orchestrator.cli import main
    assert main(["run", str(package), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    error = capsys.readouterr().err.strip()
    assert "comes from yaw.a_y_tractor" in error and "\n" not in error
    assert not (tmp_path / "out").exists()


def test_cli_exports_the_combination(fmu_dir, tmp_path, capsys):
    from pneumaroll.orchestrator.cli import main
    out = tmp_path / "rs.ssp"
    assert main(["export-ssp", "ramp-steer", "--layout", "oe", "--vehicle", VEHICLE,
                 "--fmu-dir", str(fmu_dir), "--out", str(out)]) == 0
    assert "on the tractor-semitrailer vehicle" in capsys.readouterr().out
    with zipfile.ZipFile(out) as z:
        assert "resources/YawPlane.fmu" in z.namelist()


# ------------------------------------------------------------------ sweeps and studies
SWEEP = """
scenario = "lane-change"
layouts = ["oe", "balanced"]
stop_time = 3.0
figures = ["rearward_amplification"]
[parameters]
"truck.r_phi" = [0.9, 1.1]
"""


def _spec(tmp_path, text, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_sweep_of_a_steered_scenario_needs_a_steered_vehicle(tmp_path):
    from pneumaroll.orchestrator.sweep import SweepError, load_spec
    path = _spec(tmp_path, SWEEP)
    with pytest.raises(SweepError, match="steers: it needs a vehicle with a yaw plane") as caught:
        load_spec(path)
    assert "\n" not in str(caught.value)
    spec = load_spec(path, vehicle=VEHICLE)
    assert spec.steered and len(spec.cases) == 4
    # The vehicle's content is in the case ids: the same vehicle as a file elsewhere is the
    # same case, a changed semitrailer another.
    from pneumaroll.orchestrator.inputs.vehicles import BUILTIN_DIR
    text = (BUILTIN_DIR / f"{VEHICLE}.toml").read_text()
    copy = _spec(tmp_path, text, "v.toml")
    assert [c.id for c in load_spec(path, vehicle=str(copy)).cases] == [c.id for c in spec.cases]
    heavier = _spec(tmp_path, text.replace('"22680 kg"', '"25000 kg"'), "heavier.toml")
    assert not {c.id for c in load_spec(path, vehicle=str(heavier)).cases} & {
        c.id for c in spec.cases}
    in_spec = _spec(tmp_path, 'vehicle = "v.toml"\n' + SWEEP, "in_spec.toml")
    assert [c.id for c in load_spec(in_spec).cases] == [c.id for c in spec.cases]


def test_a_study_takes_the_vehicle_of_its_spec_or_the_command_line(tmp_path):
    from pneumaroll.orchestrator.design.spec import DesignError, load_spec
    study = _spec(tmp_path, """
scenarios = ["lane-change"]
layouts = ["balanced"]
stop_time = 3.0
seed = 1
[parameters]
"truck.r_phi" = {min = 0.9, max = 1.1}
[[objectives]]
figure = "rearward_amplification"
[[objectives]]
figure = "peak_ltr"
[optimize]
population = 4
generations = 1
""")
    with pytest.raises(DesignError, match="steers: it needs a vehicle with a yaw plane"):
        load_spec(study)
    spec = load_spec(study, vehicle=VEHICLE)
    assert all(r.steered and r.vehicle.name == VEHICLE for r in spec.runs.values())


@pytest.mark.slow
def test_sweep_rows_of_the_combination_are_its_single_runs(tmp_path, fmu_dir):
    import os
    from distributed import Client, LocalCluster
    from pneumaroll.orchestrator.sweep import load_spec, run_sweep
    from pneumaroll.orchestrator.sweep.store import read_table
    os.environ["PNEUMAROLL_FMU_DIR"] = str(fmu_dir)
    spec = load_spec(_spec(tmp_path, SWEEP.replace("[0.9, 1.1]", "[1.1]")), vehicle=VEHICLE)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        out = run_sweep(spec, tmp_path / "sweep", client=client, progress=False, plots=False)
    df = read_table(out["table"])
    assert set(df["status"]) == {"finished"}
    for row in df.to_dict("records"):
        single = run("lane-change", row["layout"], vehicle=VEHICLE, stop_time=3.0,
                     overrides={"truck.r_phi": 1.1}, fmu_dir=fmu_dir)
        from pneumaroll.orchestrator.report.summary import key_figures
        assert row["rearward_amplification"] == key_figures(single)["rearward_amplification"]
