"""The coupled system as an SSP 1.0 package: export, schema, determinism, other tools
(libcosim, Ecos, fmpy.ssp) against the pneumaroll master, and packages written by hand."""
from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

import pneumaroll as P
from pneumaroll import signals
from pneumaroll.orchestrator.cli import main
from pneumaroll.orchestrator import run
from pneumaroll.orchestrator.inputs.scenarios import load
from pneumaroll.orchestrator.ssp import SspError
from pneumaroll.orchestrator.ssp.export import export_ssp, build_scenario_fmu
from pneumaroll.orchestrator.ssp.profile import PARAMETER_SET
from pneumaroll.orchestrator.ssp.execute import run_package
from pneumaroll.signal_data import SignalDataError, from_data, to_data

from ecos_host import ecos_values

H = 1e-3
T_PEAK = {"balanced": 3.0, "oe": 7.5}
"""Cornering runs are cut here: each layout's peak roll comes before (2.64 s and 7.05 s)."""
SCHEMA = Path(importlib.util.find_spec("fmpy.ssp").origin).parent / "schema"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}


@pytest.fixture(scope="module")
def packages(fmus, tmp_path_factory):
    """The cornering package of each layout (with the FMUs of this session)."""
    folder = tmp_path_factory.mktemp("ssp")
    fmu_dir = Path(fmus["TruckMultibody"]).parent
    return {layout: export_ssp("cornering", layout, folder / f"cornering_{layout}.ssp",
                               fmu_dir=fmu_dir) for layout in ("oe", "balanced")}


@pytest.fixture(scope="module")
def master_rolls(packages):
    """Roll on the 10 ms output grid of the pneumaroll master running each package, both
    exchange orders, up to T_PEAK."""
    out = {}
    for layout, path in packages.items():
        for exchange in ("standard", "consistent"):
            result = run_package(path, exchange=exchange, stop_time=T_PEAK[layout])
            assert result.success, result.message
            out[layout, exchange] = (result["time"], result["truck.roll"])
    return out


def _on_grid(times, per_step_roll):
    """Samples of a roll recorded after every step k (time (k+1) H) at the master's times."""
    k = np.rint(np.asarray(times) / H).astype(int)
    return np.asarray(per_step_roll)[k[1:] - 1]


def _relative(a, b):
    return abs(a - b) / abs(b)


# ------------------------------------------------------------------------ signals as data
def test_signal_data_round_trip_is_exact():
    signal = signals.Sum((signals.Trapezoid(-0.15 * P.G, 2.0, 7.0, 0.2),
                          signals.Sine(0.3, 0.16, 1.0, 2.0),
                          signals.HalfSineBump(0.0762, 0.5, 0.06),
                          signals.Table((0.0, 1.0, 3.0), (0.0, 0.1, -0.2)),
                          signals.Constant(1e-3)))
    again = from_data(json.loads(json.dumps(to_data(signal))))
    assert again == signal
    t = np.linspace(0.0, 10.0, 1001)
    assert [again(x) for x in t] == [signal(x) for x in t]


def test_signal_data_refuses_unknown_types_and_fields():
    with pytest.raises(SignalDataError, match="unknown signal type 'ramp'"):
        from_data({"type": "ramp"})
    with pytest.raises(SignalDataError, match="unknown field 'height'"):
        from_data({"type": "constant", "value": 1.0, "height": 2.0})


# --------------------------------------------------------------------------- scenario FMU
def test_scenario_fmu_plays_the_cornering_manoeuvre(tmp_path):
    from fmpy import simulate_fmu
    path = build_scenario_fmu(load("cornering"), tmp_path / "ScenarioPlayer.fmu")
    r = simulate_fmu(str(path), stop_time=8.0, step_size=0.05, output_interval=0.05)
    a = dict(zip(np.round(r["time"], 6), r["a_y"]))
    g15 = -0.15 * 9.80665
    # docs/model.md section 6: 0 until 2 s, ramp over 0.2 s, hold, ramp back from 7 s.
    assert a[1.0] == 0.0 and a[2.0] == 0.0 and a[7.2] == 0.0
    assert a[2.1] == pytest.approx(0.5 * g15, rel=1e-12)
    assert a[5.0] == pytest.approx(g15, rel=1e-12)
    assert a[7.05] == pytest.approx(0.75 * g15, rel=1e-12)
    assert all(np.all(r[f"z_r_{c}"] == 0.0) for c in P.ALL_CORNERS)


# ------------------------------------------------------------------------ package content
def test_package_follows_the_profile_and_validates(packages):
    path = packages["balanced"]
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
        ssd = etree.fromstring(archive.read("SystemStructure.ssd"))
        ssd_schema = etree.XMLSchema(file=str(SCHEMA / "SystemStructureDescription.xsd"))
        assert ssd_schema.validate(ssd), ssd_schema.error_log
        assert ssd.get("version") == "1.0"
        for prefix in ("ssd", "ssc", "ssv"):
            assert ssd.nsmap[prefix] == NS[prefix]  # literal prefixes on the root
        components = ssd.findall("ssd:System/ssd:Elements/ssd:Component", NS)
        assert [c.get("name") for c in components] == ["truck", "pneumatics", "scenario"]
        connectors = {}
        for c in components:
            assert c.get("type") == "application/x-fmu-sharedlibrary"
            assert c.get("source") in names and c.get("source").startswith("resources/")
            for e in c.findall("ssd:Connectors/ssd:Connector", NS):
                assert e.find("ssc:Real", NS) is not None
                connectors[c.get("name"), e.get("name")] = e.get("kind")
        links = ssd.findall("ssd:System/ssd:Connections/ssd:Connection", NS)
        assert len(links) == 12 + 7  # coupling interface + a_y and six road heights
        for e in links:
            assert connectors[e.get("startElement"), e.get("startConnector")] == "output"
            assert connectors[e.get("endElement"), e.get("endConnector")] == "input"
        step = ssd.find("ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation"
                        "[@type='com.opensimulationplatform']/osp:Algorithm/"
                        "osp:FixedStepAlgorithm", NS)
        assert float(step.get("baseStepSize")) == 1e-3
        assert float(ssd.find("ssd:DefaultExperiment", NS).get("stopTime")) == load("cornering").stop_time
        binding = components[0].find("ssd:ParameterBindings/ssd:ParameterBinding", NS)
        ssv = etree.fromstring(archive.read(binding.get("source")))
        ssv_schema = etree.XMLSchema(file=str(SCHEMA / "SystemStructureParameterValues.xsd"))
        assert ssv_schema.validate(ssv), ssv_schema.error_log
        assert ssv.get("name") == "pneumaroll"
        # The truck's static airspring load, derived from the pneumatics: 70 psig x 75 in2.
        F0 = ssv.find("ssv:Parameters/ssv:Parameter[@name='F0']/ssv:Real", NS).get("value")
        assert float(F0) == pytest.approx(23353.0, rel=1e-3)


def test_overrides_become_the_named_parameter_set(fmus, tmp_path):
    path = export_ssp("cornering", "oe", tmp_path / "p.ssp", overrides={"truck.r_phi": 1.2,
                      "pneumatics.V0": "800 in3"}, fmu_dir=Path(fmus["TruckMultibody"]).parent)
    with zipfile.ZipFile(path) as archive:
        values = {}
        for member in ("resources/truck.ssv", "resources/pneumatics.ssv"):
            root = etree.fromstring(archive.read(member))
            assert root.get("name") == "pneumaroll"
            for p in root.findall("ssv:Parameters/ssv:Parameter", NS):
                values[member.split("/")[1][:-4], p.get("name")] = float(
                    p.find("ssv:Real", NS).get("value"))
    assert values["truck", "r_phi"] == 1.2
    assert values["pneumatics", "V0"] == pytest.approx(800 * 0.0254 ** 3, rel=1e-12)
    # libcosim applies the bound sets without being asked.
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    ex = CosimExecution.from_ssp_file(str(path))
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    assert ex.step()
    for role, name in (("truck", "r_phi"), ("pneumatics", "V0")):
        vr = {v.name.decode(): v.reference for v in ex.slave_variables(index[role])}[name]
        assert observer.last_real_values(index[role], [vr])[0] == values[role, name]


@pytest.mark.slow
def test_export_run_export_gives_the_same_package(packages, fmus, tmp_path):
    """Byte-identical archives: fixed zip timestamps and order, FMUs normalised (so even FMUs
    rebuilt from the same sources give the same package)."""
    first = packages["oe"].read_bytes()
    assert run_package(packages["oe"], stop_time=0.1).success
    from pneumaroll.fmus.builder.build import build_fmu
    rebuilt = tmp_path / "rebuilt"
    for name in ("TruckMultibody", "PneumaticSuspensionOE"):
        build_fmu(name, rebuilt)
    again = export_ssp("cornering", "oe", tmp_path / "again.ssp", fmu_dir=rebuilt)
    assert hashlib.sha256(again.read_bytes()).digest() == hashlib.sha256(first).digest()


# ------------------------------------------------------------------------------ other tools
def test_libcosim_runs_the_package_like_the_standard_exchange(packages, master_rolls):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    for layout, path in packages.items():
        ex = CosimExecution.from_ssp_file(str(path))  # step from the OSP annotation
        truck = {s.name.decode(): s.index for s in ex.slave_infos()}["truck"]
        roll_vr = {v.name.decode(): v.reference for v in ex.slave_variables(truck)}["roll"]
        observer = CosimObserver.create_last_value()
        ex.add_observer(observer)
        roll = []
        for _ in range(int(round(T_PEAK[layout] / H))):
            assert ex.step()
            roll.append(observer.last_real_values(truck, [roll_vr])[0])
        times, standard = master_rolls[layout, "standard"]
        theirs = _on_grid(times, roll)
        assert np.max(np.abs(theirs - standard[1:])) <= 1e-9 * np.max(np.abs(standard))
        assert _relative(theirs.min(), standard.min()) < 1e-9
        _, consistent = master_rolls[layout, "consistent"]
        # The orders differ by O(H): 1.7e-3 (balanced) and 2.8e-4 (OE) of the peak at 1 ms.
        assert _relative(theirs.min(), consistent.min()) < 2.5e-3


def test_ecos_runs_the_package_like_the_standard_exchange(packages, master_rolls):
    for layout, path in packages.items():
        roll = ecos_values(H, int(round(T_PEAK[layout] / H)), ssp=path)
        times, standard = master_rolls[layout, "standard"]
        theirs = _on_grid(times, roll)
        assert np.max(np.abs(theirs - standard[1:])) <= 1e-9 * np.max(np.abs(standard))
        _, consistent = master_rolls[layout, "consistent"]
        assert _relative(theirs.min(), consistent.min()) < 2.5e-3


def test_ecos_applies_the_parameter_set_only_when_named(fmus, tmp_path):
    path = export_ssp("cornering", "oe", tmp_path / "p.ssp", overrides={"truck.r_phi": 1.2},
                      fmu_dir=Path(fmus["TruckMultibody"]).parent)
    seen = {name: ecos_values(1e-3, 1, "truck::r_phi", ssp=path, parameter_set=name)[0]
            for name in (PARAMETER_SET, None)}
    assert seen == {PARAMETER_SET: 1.2, None: P.TruckParams().r_phi}


def test_ecos_command_line_recipe_runs_the_package_quietly(packages, master_rolls, tmp_path):
    """docs/ssp.md's shell block for Ecos's command-line tool, run as written (it sets the
    execute bit of the installed tool, the one-time step it documents): nothing printed at
    its log level, and its roll is the standard exchange's."""
    import re
    import shutil
    import subprocess
    import sys
    from ecos_host import tbb_lib_dir
    if importlib.util.find_spec("ecospy") is None:
        pytest.skip("ecospy is not installed (pip install ecospy tbb)")
    if tbb_lib_dir() != Path(sys.prefix) / "lib":
        pytest.skip("the recipe finds libtbb.so.12 in $VIRTUAL_ENV/lib (pip install tbb there)")
    tool = Path(importlib.util.find_spec("ecospy").origin).parent / "binaries" / "ecos"
    if not tool.is_file():
        pytest.skip(f"this ecospy wheel has no command-line tool ({tool})")
    if shutil.which("bash") is None:
        pytest.skip("the recipe is a bash block")
    docs = (Path(__file__).parents[1] / "docs" / "ssp.md").read_text()
    block = next(b for b in re.findall(r"```sh\n(.*?)```", docs, re.S) if "ecospy" in b)
    shutil.copy(packages["balanced"], tmp_path / "cornering_balanced.ssp")
    env = dict(os.environ, VIRTUAL_ENV=sys.prefix,
               PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run(["bash", "-e", "-c", block], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert proc.stdout == "" and proc.stderr == ""
    lines = (tmp_path / "cornering_balanced.csv").read_text().strip().splitlines()
    header = [h.strip() for h in lines[0].split(",")]
    table = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    k = np.rint(table[:, header.index("time")] / H).astype(int)
    roll = dict(zip(k, table[:, header.index("truck::roll[REAL]")]))
    times, standard = master_rolls["balanced", "standard"]
    theirs = np.array([roll[int(round(t / H))] for t in times])
    # Its CSV holds 6 decimals (rad, so 4-5 digits of the roll): equal to the last printed one.
    assert np.max(np.abs(theirs - standard)) <= 0.5e-6 + 1e-12
    assert np.max(np.abs(theirs)) > 0.02


def test_fmpy_ssp_runs_the_package(packages, master_rolls):
    """fmpy.ssp starts every connector at 0 (the truck's first step sees F = 0, a symmetric
    jolt that hardly rolls the body) and ignores parameter bindings; the roll peak still
    agrees with the standard exchange order closely."""
    from fmpy.ssp.simulation import simulate_ssp
    for layout, path in packages.items():
        result = simulate_ssp(str(path), stop_time=T_PEAK[layout], step_size=H)
        # Its rows are labelled with the time before the step; the F = 0 start shows in the
        # heave, which the master's consistent start does not have.
        assert abs(result["truck.heave"][:50]).max() > 1e-4
        times, standard = master_rolls[layout, "standard"]
        # On the master's grid (docs/ssp.md: measured 3.6e-9 balanced, 4.0e-8 OE of the peak;
        # peaks 2.8e-9 and 1.0e-9).  Its every-step peak against the master's 10 ms samples
        # differs by ~1e-5: the sampling, not the coupling.
        theirs = _on_grid(times, result["truck.roll"])
        assert np.max(np.abs(theirs - standard[1:])) <= 1e-6 * np.max(np.abs(standard))
        assert _relative(theirs.min(), standard.min()) < 1e-7


# ---------------------------------------------------------------------- the exchange orders
def test_consistent_exchange_is_the_more_accurate(master_rolls):
    """Both orders are first order in H; against the monolithic reference the consistent one
    (the default) is the closer in both layouts."""
    for layout in ("oe", "balanced"):
        reference = run("cornering", layout, algorithm="monolithic", stop_time=T_PEAK[layout])
        peak = reference["truck.roll"].min()
        err = {e: abs(master_rolls[layout, e][1].min() - peak) for e in ("standard", "consistent")}
        assert err["consistent"] < err["standard"], (layout, err)


def test_exchange_difference_is_first_order_in_the_step():
    gaps = []
    for step in (1e-3, 5e-4):
        peaks = [run("cornering", "balanced", step=step, stop_time=3.0, exchange=e)["truck.roll"].min()
                 for e in ("standard", "consistent")]
        gaps.append(abs(peaks[0] - peaks[1]))
    assert 1.8 < gaps[0] / gaps[1] < 2.2


# ------------------------------------------------------------------ packages not ours
def _foreign_package(fmus, path, connections, extra_truck="", truck_params=None):
    """A package written by hand: other component names, inline parameter values, no
    scenario FMU (a constant a_y as the truck input's start value)."""
    params = "".join(f'<ssv:Parameter name="{k}"><ssv:Real value="{v!r}"/></ssv:Parameter>'
                     for k, v in (truck_params or {}).items())
    conn = "".join(f'<ssd:Connection startElement="{a}" startConnector="{b}" endElement="{c}" '
                   f'endConnector="{d}"/>' for a, b, c, d in connections)
    kinds = {}
    for a, b, c, d in connections:
        kinds.setdefault(a, set()).add((b, "output"))
        kinds.setdefault(c, set()).add((d, "input"))

    def connectors(name):
        return "".join(f'<ssd:Connector name="{n}" kind="{k}"><ssc:Real/></ssd:Connector>'
                       for n, k in sorted(kinds.get(name, ())))
    ssd = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="{NS['ssd']}" xmlns:ssc="{NS['ssc']}"
    xmlns:ssv="{NS['ssv']}" xmlns:osp="{NS['osp']}" version="1.0" name="hand-made">
 <ssd:System name="rig"><ssd:Elements>
  <ssd:Component name="chassis" type="application/x-fmu-sharedlibrary" source="resources/t.fmu">
   <ssd:Connectors>{connectors("chassis")}</ssd:Connectors>
   <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
    <ssv:ParameterSet version="1.0" name="inline"><ssv:Parameters>{params}</ssv:Parameters>
    </ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
  </ssd:Component>
  <ssd:Component name="air" type="application/x-fmu-sharedlibrary" source="resources/p.fmu">
   <ssd:Connectors>{connectors("air")}</ssd:Connectors></ssd:Component>{extra_truck}
 </ssd:Elements><ssd:Connections>{conn}</ssd:Connections></ssd:System>
 <ssd:DefaultExperiment startTime="0" stopTime="1.0"><ssd:Annotations>
  <ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>
   <osp:FixedStepAlgorithm baseStepSize="0.001"/></osp:Algorithm></ssc:Annotation>
 </ssd:Annotations></ssd:DefaultExperiment>
</ssd:SystemStructureDescription>"""
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("SystemStructure.ssd", ssd)
        archive.write(fmus["TruckMultibody"], "resources/t.fmu")
        archive.write(fmus["PneumaticSuspensionOE"], "resources/p.fmu")
        archive.write(fmus["ScenarioPlayer"], "resources/s.fmu")
    return path


COUPLING = ([("chassis", f"{q}_{c}", "air", f"{q}_{c}") for q in "xv" for c in P.CORNERS]
            + [("air", f"F_{c}", "chassis", f"F_{c}") for c in P.CORNERS])


def test_a_hand_written_package_runs_like_libcosim(fmus, tmp_path):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    a_y = -0.15 * P.G
    path = _foreign_package(fmus, tmp_path / "hand.ssp", COUPLING,
                            truck_params={"a_y": a_y, "r_phi": 1.2})
    ours = run_package(path, exchange="standard")
    assert ours.success and ours.metadata["package"]["truck"] == "chassis"
    assert ours.metadata["overrides"]["truck.r_phi"] == 1.2
    assert np.all(ours["input.a_y"] == a_y)
    ex = CosimExecution.from_ssp_file(str(path))
    truck = {s.name.decode(): s.index for s in ex.slave_infos()}["chassis"]
    roll_vr = {v.name.decode(): v.reference for v in ex.slave_variables(truck)}["roll"]
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    roll = []
    for _ in range(1000):
        assert ex.step()
        roll.append(observer.last_real_values(truck, [roll_vr])[0])
    theirs = _on_grid(ours["time"], roll)
    assert np.max(np.abs(theirs - ours["truck.roll"][1:])) <= 1e-9 * np.max(np.abs(theirs))
    assert theirs.min() < -0.005  # it rolls outward (to the left) under a right-hand turn


SCENARIO_FROM_TRUCK = '''
  <ssd:Component name="source" type="application/x-fmu-sharedlibrary" source="resources/t.fmu">
   <ssd:Connectors><ssd:Connector name="roll" kind="output"><ssc:Real/></ssd:Connector>
   </ssd:Connectors></ssd:Component>'''


@pytest.mark.parametrize("case, match", [
    ("missing", "no pair of components is connected by the coupling interface"),
    ("alien-source", "truck input 'a_y' comes from source.roll"),
    ("version", "SSP version '2.0'"),
    ("schema", "does not validate against SSP 1.0"),
])
def test_packages_without_the_coupling_interface_are_refused(fmus, tmp_path, capsys, case,
                                                             match):
    path = tmp_path / f"{case}.ssp"
    if case == "missing":
        _foreign_package(fmus, path, COUPLING[:-1])
    elif case == "alien-source":
        _foreign_package(fmus, path, COUPLING + [("source", "roll", "chassis", "a_y")],
                         extra_truck=SCENARIO_FROM_TRUCK)
    else:
        _foreign_package(fmus, tmp_path / "ok.ssp", COUPLING)
        with zipfile.ZipFile(tmp_path / "ok.ssp") as src, zipfile.ZipFile(path, "w") as dst:
            for name in src.namelist():
                data = src.read(name)
                if name == "SystemStructure.ssd":
                    data = data.replace(b'version="1.0" name="hand-made"',
                                        b'version="2.0" name="hand-made"' if case == "version"
                                        else b'version="1.0" label="hand-made"')
                dst.writestr(name, data)
    with pytest.raises(SspError, match=match):
        run_package(path)
    assert main(["run", str(path), "--quiet", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match.split("'")[0] in err[0]


def test_cli_export_and_run(fmus, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PNEUMAROLL_FMU_DIR", str(Path(fmus["TruckMultibody"]).parent))
    out = tmp_path / "c.ssp"
    assert main(["export-ssp", "s-turn", "--layout", "balanced", "--set",
                 "truck.r_phi=1.1", "--out", str(out)]) == 0
    assert main(["run", str(out), "--stop-time", "0.2", "--exchange", "standard", "--quiet",
                 "--out", str(tmp_path / "r")]) == 0
    settings = json.loads((tmp_path / "r" / "summary.json").read_text())["settings"]
    assert settings["exchange"] == "standard" and settings["scenario"] == "s-turn"
    assert settings["overrides"]["truck.r_phi"] == 1.1
    assert main(["export-ssp", "valve-bench", "--layout", "oe", "--out", str(out)]) == 2
    assert main(["run", str(out), "--layout", "oe", "--out", str(tmp_path / "r")]) == 2
    assert "does not apply to an SSP package" in capsys.readouterr().err


@pytest.mark.slow
def test_compare_runs_a_pair_of_packages_like_the_scenario(packages, fmus, tmp_path):
    """``compare`` on the two cornering packages gives the key figures and verdicts of
    ``compare cornering`` (same FMUs, same parameters, same signals)."""
    from pneumaroll.orchestrator.studies.compare import compare
    fmu_dir = Path(fmus["TruckMultibody"]).parent
    from_packages = compare([str(packages["oe"]), str(packages["balanced"])], tmp_path / "a",
                            log=lambda m: None)
    # The packages run at their 1 ms step with the inputs held, as generic masters do.
    from_scenario = compare(["cornering"], tmp_path / "b", fmu_dir=fmu_dir, log=lambda m: None,
                            step=0.001, extrapolation=0)
    assert (tmp_path / "a" / "key_figures.md").read_text() == \
        (tmp_path / "b" / "key_figures.md").read_text()
    assert [v["verdict"] for v in from_packages["verdicts"]] == \
        [v["verdict"] for v in from_scenario["verdicts"]]
    with pytest.raises(SspError, match="needs both layouts"):
        compare([str(packages["oe"])], tmp_path / "c", log=lambda m: None)
