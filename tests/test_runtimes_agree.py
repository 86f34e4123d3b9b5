"""The native truck FMU against the Python-runtime one, in whole co-simulations: the same
scenario, layout, master and FMI version with either truck FMU gives every recorded signal
equal to the documented bound (docs/native.md)."""
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pneumaroll.fmus.builder.build import build_fmu, fmu_file_name
from pneumaroll.orchestrator import run
from pneumaroll.orchestrator.inputs.scenarios import builtin_names

BOUND = 1e-9
"""Largest difference of a signal between the two runtimes, relative to the signal's largest
magnitude over the run (at least 1e-6 of its unit).  The arithmetic differs in the matrix
exponential (Pade [13/13] in C, the project's numpy one in Python: about 1e-15 relative a
matrix) and in the order numpy sums the matrix products; across a lift-off the two
bisections land within their tolerance (1e-9 of a step) of each other.  Measured: 9e-11
(rollover-threshold, OE, Jacobi)."""


@pytest.fixture(scope="module")
def python_trucks(tmp_path_factory):
    """The Python-runtime truck FMUs, FMI 2.0 and 3.0."""
    folder = tmp_path_factory.mktemp("python_truck")
    return {v: build_fmu("TruckMultibody", folder, fmi_version=v, runtime="python") for v in (2, 3)}


def _native_trucks(fmus):
    folder = fmus["TruckMultibody"].parent
    return {v: folder / fmu_file_name("TruckMultibody", v) for v in (2, 3)}


def _worst(native, python):
    assert native.names == python.names and len(native) == len(python)
    worst, where = 0.0, None
    for name in native.names:
        a, b = native[name], python[name]
        scale = max(float(np.max(np.abs(b))), 1e-6)
        diff = float(np.max(np.abs(a - b))) / scale if len(b) else 0.0
        if not math.isfinite(diff) or diff > worst:
            worst, where = diff, name
    return worst, where


def _agree(fmus, python_trucks, scenario, layout, algorithm, version, stop_time=None):
    natives = _native_trucks(fmus)
    kwargs = dict(layout=layout, algorithm=algorithm, stop_time=stop_time, fmi_version=version,
                  fmu_dir=fmus["TruckMultibody"].parent)
    native = run(scenario, truck_fmu=natives[version], **kwargs)
    python = run(scenario, truck_fmu=python_trucks[version], **kwargs)
    return _worst(native, python)


@pytest.mark.parametrize("name", ["TruckMultibody", "YawPlane", "ScenarioPlayer"])
def test_the_built_fmu_is_native(fmus, name, tmp_path):
    import subprocess
    import zipfile
    with zipfile.ZipFile(fmus[name]) as archive:
        assert 'needsExecutionTool="false"' in archive.read("modelDescription.xml").decode()
        assert not [n for n in archive.namelist() if n.endswith(".py")]
        assert any(n.startswith("sources/model_") for n in archive.namelist())
        (tmp_path / "fmu.so").write_bytes(archive.read(f"binaries/linux64/{name}.so"))
    dynamic = subprocess.run(["readelf", "-d", str(tmp_path / "fmu.so")], capture_output=True,
                             text=True, check=True).stdout
    needed = {line.split("[")[1].split("]")[0] for line in dynamic.splitlines() if "(NEEDED)" in line}
    assert needed <= {"libc.so.6", "libm.so.6"}, needed


@pytest.mark.parametrize("scenario, layout, algorithm, version, stop", [
    ("rollover-threshold", "oe", "jacobi", 2, None),        # lift-off and the wheels' landing
    ("bump", "balanced", "gauss-seidel", 2, None),          # the road under the tires
    ("s-turn", "oe", "adaptive", 3, 6.0),                   # FMI 3.0, steps of several sizes
])
def test_both_runtimes_record_the_same_run(fmus, python_trucks, scenario, layout, algorithm,
                                           version, stop):
    worst, where = _agree(fmus, python_trucks, scenario, layout, algorithm, version, stop)
    assert worst <= BOUND, f"{where}: {worst:.3g}"


def _unsteered():
    """The built-in scenarios a tractor alone runs (the steered ones need a yaw plane)."""
    from pneumaroll.orchestrator.inputs.scenarios import load
    return [name for name in builtin_names() if not load(name).steered]


@pytest.mark.slow
@pytest.mark.parametrize("scenario", _unsteered())
def test_every_scenario_with_both_runtimes(fmus, python_trucks, scenario):
    worst, where = _agree(fmus, python_trucks, scenario, "oe", "jacobi", 2)
    assert worst <= BOUND, f"{scenario}, {where}: {worst:.3g}"


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel", "adaptive"])
@pytest.mark.parametrize("layout", ["balanced", "cross_member"])
def test_each_master_and_version_with_both_runtimes(fmus, python_trucks, layout, algorithm,
                                                    version):
    if layout == "cross_member":
        layout = str(Path(__file__).resolve().parent.parent / "examples" / "layouts" / "cross_member.toml")
    worst, where = _agree(fmus, python_trucks, "rollover-threshold", layout, algorithm, version)
    assert worst <= BOUND, f"{where}: {worst:.3g}"


# ------------------------------------------------------------------ native pneumatics

def _python_pneumatics_folder(fmus, folder, builds=(("PneumaticSuspensionOE", 2),)):
    """A copy of the built FMU set (every FMU native) with the pneumatic FMUs of ``layouts``
    built with the Python runtime: the reference the native pneumatics are checked against
    (the same native truck in both runs)."""
    import shutil
    for path in Path(fmus["TruckMultibody"]).parent.glob("*.fmu"):
        shutil.copy(path, folder / path.name)
    for name, version in builds:
        build_fmu(name, folder, fmi_version=version, runtime="python")
    return folder


@pytest.fixture(scope="module")
def native_oe(fmus):
    """The built set: the pneumatics are native by default."""
    return Path(fmus["PneumaticSuspensionOE"]).parent


@pytest.fixture(scope="module")
def python_oe(fmus, tmp_path_factory):
    return _python_pneumatics_folder(fmus, tmp_path_factory.mktemp("python_oe"))


def test_the_native_pneumatics_record_the_python_runs_bit_for_bit(native_oe, python_oe):
    import zipfile
    with zipfile.ZipFile(native_oe / "PneumaticSuspensionOE.fmu") as archive:
        assert 'needsExecutionTool="false"' in archive.read("modelDescription.xml").decode()
    with zipfile.ZipFile(python_oe / "PneumaticSuspensionOE.fmu") as archive:
        assert 'needsExecutionTool="true"' in archive.read("modelDescription.xml").decode()
    for scenario, stop in (("cornering", 8.0), ("bump", None)):
        native = run(scenario, layout="oe", stop_time=stop, fmu_dir=native_oe)
        python = run(scenario, layout="oe", stop_time=stop, fmu_dir=python_oe)
        assert native.names == python.names
        for name in native.names:
            assert np.array_equal(native[name], python[name]), (scenario, name)


def test_radially_compliant_airsprings_record_the_python_run_bit_for_bit(fmus, native_oe):
    """A variant of the native model (its airsprings' own iteration translated with the
    kernel): the bump with OE and compliant bags, every signal as with the Python FMU."""
    python_dir = Path(fmus["TruckMultibody"]).parent
    overrides = {"pneumatics.radial_compliance": 2e-9}
    native = run("bump", layout="oe", fmu_dir=native_oe, overrides=overrides)
    python = run("bump", layout="oe", fmu_dir=python_dir, overrides=overrides)
    rigid = run("bump", layout="oe", fmu_dir=native_oe)
    assert native.success and native.names == python.names
    for name in native.names:
        assert np.array_equal(native[name], python[name]), name
    assert not np.array_equal(native["pneumatics.p_ml"], rigid["pneumatics.p_ml"])  # they bulged


def test_a_variants_own_check_refuses_in_the_pythons_words(native_oe):
    """The master checks a parameter set before it runs; a host that does not meets the
    native model's check, in the words the Python slave says."""
    import fmpy
    messages = []
    def logger(_env, _name, status, _category, message):
        messages.append(message.decode())
    with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
        fmpy.simulate_fmu(str(native_oe / "PneumaticSuspensionOE.fmu"), stop_time=0.01,
                          step_size=1e-3, logger=logger,
                          start_values={"heat_transfer_coefficient": 25.0, "n": 1.0})
    refused = [m for m in messages if m.startswith("parameters refused")]
    assert refused == ["parameters refused: heat_transfer_coefficient > 0 needs n > 1 (the "
                       "heat model's air has c_v = R / (n - 1)), got n = ..."], messages


PLAN_VARIANTS = [
    {"pneumatics.tau_valve": 0.05},                                   # a valve lag
    {"pneumatics.heat_transfer_coefficient": 25.0},                   # the heat model
    {"pneumatics.heat_transfer_coefficient": 25.0, "pneumatics.tau_valve": 0.02},
    {"pneumatics.lump_hose_volume": False},                           # other node volumes
    {"pneumatics.lump_hose_volume": False, "pneumatics.tau_valve": 0.01},
]
"""Parameter sets whose network has another plan (or other node volumes) than the start
values': each selects another variant of the native model (docs/native.md).  The values are
not those the variants were traced at (tau_valve 0.05 is, to show it does not matter)."""


def _same_run_bit_for_bit(native_dir, python_dir, scenario, stop, **kwargs):
    native = run(scenario, stop_time=stop, fmu_dir=native_dir, **kwargs)
    python = run(scenario, stop_time=stop, fmu_dir=python_dir, **kwargs)
    assert native.success and python.success, (native.message, python.message)
    assert native.names == python.names
    unequal = [n for n in native.names if not np.array_equal(native[n], python[n])]
    assert not unequal, f"{scenario} {kwargs}: {unequal[:5]}"
    return native


@pytest.fixture(scope="module")
def default_oe_run(native_oe):
    return run("cornering", layout="oe", stop_time=3.0, fmu_dir=native_oe)


@pytest.mark.parametrize("override", PLAN_VARIANTS)
def test_each_plan_variant_records_the_python_run_bit_for_bit(native_oe, python_oe,
                                                             default_oe_run, override):
    native = _same_run_bit_for_bit(native_oe, python_oe, "cornering", 3.0, layout="oe",
                                   overrides=override)
    # the parameters act: the run is not the default one
    assert not np.array_equal(native["pneumatics.F_ml"], default_oe_run["pneumatics.F_ml"])


@pytest.mark.slow
@pytest.mark.parametrize("override", PLAN_VARIANTS)
def test_each_plan_variant_of_balanced_fmi3_and_a_layout_file_bit_for_bit(native_set, python_set,
                                                                         override):
    python_dir = python_set
    for layout, version in (("balanced", 2), ("balanced", 3), ("oe", 3), (str(AUX), 2)):
        _same_run_bit_for_bit(native_set, python_dir, "cornering", 3.0, layout=layout,
                              fmi_version=version, overrides=override)


LAYOUT_FILES = Path(__file__).resolve().parent.parent / "examples" / "layouts"
AUX = LAYOUT_FILES / "balanced_aux.toml"
"""A shipped layout file the native model covers (cross_member's, whose hoses carry a transport
delay, is tested in tests/test_native_stepping.py)."""


@pytest.fixture(scope="module")
def native_set(fmus, tmp_path_factory):
    """The built set (every FMU native) and the shipped balanced_aux layout file's FMU (FMI
    2.0), native as every layout file's is by default."""
    import shutil
    from pneumaroll.fmus.builder.layout_fmu import build_layout_fmu
    from pneumaroll.orchestrator.inputs.layout_files import resolve_layout
    folder = tmp_path_factory.mktemp("native_set")
    for path in Path(fmus["TruckMultibody"]).parent.glob("*.fmu"):
        shutil.copy(path, folder / path.name)
    build_layout_fmu(resolve_layout(str(AUX)), folder)
    return folder


@pytest.fixture(scope="module")
def python_set(fmus, tmp_path_factory):
    """OE (FMI 3.0), balanced (FMI 2.0 and 3.0) and the balanced_aux layout file (FMI 2.0)
    with the Python runtime, with the rest of the built set."""
    from pneumaroll.fmus.builder.layout_fmu import build_layout_fmu
    from pneumaroll.orchestrator.inputs.layout_files import resolve_layout
    folder = _python_pneumatics_folder(fmus, tmp_path_factory.mktemp("python_set"), (
        ("PneumaticSuspensionOE", 3), ("PneumaticSuspensionBalanced", 3),
        ("PneumaticSuspensionBalanced", 2)))
    build_layout_fmu(resolve_layout(str(AUX)), folder, runtime="python")
    return folder


def test_a_layout_whose_kernel_the_native_model_cannot_carry_is_built_with_python(
        tmp_path, capsys):
    """A layout file with a valve feeding a volume (its flows a kernel the C translation does
    not cover): built with the Python runtime, said in one line."""
    from pneumaroll.orchestrator.cli import main
    text = AUX.read_text().replace('port = "valve_left.A"', 'port = "aux_left"', 1)
    assert 'port = "aux_left"' in text
    (tmp_path / "valve_on_volume.toml").write_text(text)
    out = tmp_path / "out"
    code = main(["build-fmus", "--layout", str(tmp_path / "valve_on_volume.toml"), "--out",
                 str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 0 and err.count("\n") == 1, err
    assert "built with the Python runtime" in err
    assert "a valve on a volume (valve_left feeds aux_left)" in err
    (fmu,) = out.glob("*.fmu")
    description = zipfile.ZipFile(fmu).read("modelDescription.xml").decode()
    assert 'needsExecutionTool="true"' in description


@pytest.mark.slow
def test_the_native_balanced_and_fmi3_pneumatics_record_the_python_runs(native_oe, python_set):
    folder, python_dir = native_oe, python_set
    for layout, version in (("balanced", 2), ("balanced", 3), ("oe", 3)):
        for scenario in ("cornering", "rollover-threshold", "bump", "s-turn"):
            native = run(scenario, layout=layout, fmi_version=version, fmu_dir=folder)
            python = run(scenario, layout=layout, fmi_version=version, fmu_dir=python_dir)
            worst, where = _worst(native, python)
            assert worst <= BOUND, f"{layout} FMI {version} {scenario}, {where}: {worst:.3g}"


# ------------------------------------------------------------------ native yaw plane

@pytest.fixture(scope="module")
def python_yaw_plane(fmus, tmp_path_factory):
    """A copy of the built FMU set (the yaw plane native) with the Python-runtime yaw plane."""
    import shutil
    folder = tmp_path_factory.mktemp("python_yaw")
    for path in Path(fmus["TruckMultibody"]).parent.glob("*.fmu"):
        shutil.copy(path, folder / path.name)
    build_fmu("YawPlane", folder, runtime="python")
    return folder


YAW_BOUND = 1e-9
"""The bound of the yaw plane's runtimes, as the truck's (BOUND).  The arithmetic differs in
the matrix exponential, the mass matrix's inverse (Gauss-Jordan traced, LAPACK's in Python)
and numpy's order of summing the matrix-vector products.  Measured: 4.4e-12 (lane-change, OE,
Jacobi; the master's energy residual), 1.7e-12 (steady-circle to 20 s, balanced, FMI 3.0,
Gauss-Seidel); the yaw plane's own outputs step for step within 3.1e-14."""


@pytest.mark.slow
@pytest.mark.parametrize("scenario, layout, algorithm, stop", [
    ("lane-change", "oe", "jacobi", None),
    ("steady-circle", "balanced", "gauss-seidel", 20.0),
])
def test_the_steered_scenarios_with_both_yaw_plane_runtimes(fmus, python_yaw_plane, scenario,
                                                            layout, algorithm, stop):
    import zipfile
    native_dir = Path(fmus["TruckMultibody"]).parent
    with zipfile.ZipFile(native_dir / "YawPlane.fmu") as archive:
        assert 'needsExecutionTool="false"' in archive.read("modelDescription.xml").decode()
    kwargs = dict(layout=layout, algorithm=algorithm, stop_time=stop,
                  vehicle="tractor-semitrailer")
    native = run(scenario, fmu_dir=native_dir, **kwargs)
    python = run(scenario, fmu_dir=python_yaw_plane, **kwargs)
    assert native.success and python.success
    assert float(np.max(np.abs(native["yaw.articulation"]))) > 1e-3  # it steered
    worst, where = _worst(native, python)
    assert worst <= YAW_BOUND, f"{where}: {worst:.3g}"
