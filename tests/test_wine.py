"""The native FMUs' win64 binaries really run: a small FMI host (``tests/native/win_host.c``),
compiled with zig for win64 and for linux64, steps the FMI 2.0 and FMI 3.0 truck, yaw plane and
scenario player (one playing a signal of every kind) and the native OE and balanced pneumatics
(``--runtime native-all``) under Wine and natively; every printed output, the serialised FMU
state and the run continued from it are the same to the bit, but for the measured units in the
last place of the C runtimes' ``pow`` (docs/native.md "Windows"). Skipped where Wine is missing (``make wine`` installs Debian's
wine64)."""
from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pneumaroll.constants import G
from test_fmi3 import fmus3  # noqa: F401  (a fixture)

HOST_SOURCE = Path(__file__).resolve().parent / "native" / "win_host.c"
STEPS, H = 1000, 1e-3  # 1 s of -0.7 g: the right wheels lift off within it
A_Y = -0.7 * G
OUTPUTS = ("roll", "F_tire_fl", "F_tire_fr", "F_tire", "F_tire_ml", "F_tire_mr", "F_tire_rl",
           "F_tire_rr", "ltr_front", "ltr_middle", "ltr_rear", "ltr")
"""The truck's outputs printed (a pneumatic FMU prints all of its own)."""
STROKES = (0.02, -0.02, 0.02, -0.02)
"""The pneumatics' held airspring strokes x_ml, x_mr, x_rl, x_rr [m]: the levelling valves fill
the compressed side and vent the extended one over the run."""
PNEUMATICS = ("PneumaticSuspensionOE", "PneumaticSuspensionBalanced")
STEER, SPEED = 0.05, 20.0
"""The yaw plane's held steer [rad] and speed [m/s] (its tire loads held at their starts, the
static loads): a step steer, the combination turning into it over the run."""
OUTPUT_ULPS = 2
"""How far apart a pneumatic output may be on the two platforms, in units in the last place:
the pressure law's ``pow`` of Windows' C runtime and of glibc differ in the last bit on a few
arguments (measured: F_rr and p_rr of one step of OE's 1000, 1 ulp; balanced bit for bit); the
state, and so every later step, stays the same to the bit."""
TARGETS = {"win64": "x86_64-windows-gnu", "linux64": "x86_64-linux-gnu"}
BINARY_FOLDERS = {2: {"win64": "win64", "linux64": "linux64"},
                  3: {"win64": "x86_64-windows", "linux64": "x86_64-linux"}}


def wine_command():
    """Debian's wine64 puts its loader in /usr/lib/wine (the ``wine`` package adds the PATH
    wrapper); any wine on the PATH does too."""
    found = shutil.which("wine64") or shutil.which("wine")
    return found or next((p for p in ("/usr/lib/wine/wine64",) if Path(p).is_file()), None)


@pytest.fixture(scope="session")
def wine(tmp_path_factory):
    """The wine command and its environment: a prefix of the session's own (made at the first
    start, about 6 s and 0.7 GB; removed afterwards), no display, quiet."""
    command = wine_command()
    if command is None:
        pytest.skip("wine is not installed (make wine installs Debian's wine64)")
    prefix = tmp_path_factory.mktemp("wineprefix")
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env.update(WINEPREFIX=str(prefix), WINEDEBUG="-all",
               WINEDLLOVERRIDES="mscoree,mshtml=")  # no Mono or Gecko installer at first start
    yield command, env
    server = shutil.which("wineserver") or Path(command).resolve().with_name("wineserver")
    if Path(server).is_file():
        subprocess.run([str(server), "-k"], env=env, capture_output=True, timeout=60)
    shutil.rmtree(prefix, ignore_errors=True)


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    """The host compiled for each platform with the FMUs' compiler and rounding flags."""
    from pneumaroll.fmus.builder.native_build import compiler, fmi_headers
    from pneumaroll.fmus.builder.native_build import NATIVE_DIR
    folder = tmp_path_factory.mktemp("hosts")
    built = {}
    for platform, target in TARGETS.items():
        exe = folder / ("host.exe" if platform == "win64" else "host")
        proc = subprocess.run(compiler() + ["-target", target, "-O2", "-std=c11", "-Wall", "-Wextra",
                                            "-Werror", "-ffp-contract=off", "-fno-fast-math",
                                            "-I", str(fmi_headers()), "-I", str(NATIVE_DIR / "fmi3"),
                                            "-o", str(exe), str(HOST_SOURCE)]
                              + (["-ldl"] if platform == "linux64" else []),
                              capture_output=True, text=True, timeout=600, cwd=folder)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        built[platform] = exe
    return built


def _host_arguments(fmu, version):
    """The token and the host's <inputs> (the truck: the airspring forces held at their start,
    F0, and a_y; the pneumatics: the strokes of :data:`STROKES`; the yaw plane: :data:`STEER`,
    :data:`SPEED`, the tire loads at their start; the scenario player: none) and <outputs>
    lists from the FMU's modelDescription."""
    from fmpy import read_model_description
    md = read_model_description(str(fmu))
    variables = {v.name: v for v in md.modelVariables}
    size = lambda v: int(v.dimensions[0].start) if getattr(v, "dimensions", None) else 1
    if "steer" in variables:
        held = [(variables["steer"], STEER), (variables["speed"], SPEED)] + [
            (v, float(v.start)) for v in md.modelVariables if v.name.startswith("F_tire_")]
        inputs = [f"{v.valueReference}={x!r}" for v, x in held]
        outputs = [v for v in md.modelVariables if v.causality == "output"]
    elif not any(v.causality == "input" for v in md.modelVariables):  # a scenario player
        inputs, outputs = ["-"], [v for v in md.modelVariables if v.causality == "output"]
    elif "a_y" in variables:
        forces = [variables[n] for n in (("F",) if version == 3 else ("F_ml", "F_mr", "F_rl", "F_rr"))]
        inputs = [f"{v.valueReference}=" + ":".join(str(v.start).split()) for v in forces]
        inputs.append(f"{variables['a_y'].valueReference}={A_Y!r}")
        outputs = [variables[n] for n in OUTPUTS if n in variables]
    else:
        strokes = [(variables["x"], STROKES)] if version == 3 else [
            (variables[f"x_{c}"], (x,)) for c, x in zip(("ml", "mr", "rl", "rr"), STROKES)]
        inputs = [f"{v.valueReference}=" + ":".join(map(repr, x)) for v, x in strokes]
        outputs = [v for v in md.modelVariables if v.causality == "output"]
    listed = [f"{v.valueReference}*{size(v)}" if size(v) > 1 else str(v.valueReference) for v in outputs]
    token = md.guid if version == 2 else md.instantiationToken
    return token, ",".join(inputs), ",".join(listed), sum(size(v) for v in outputs)


def _run(name, version, platform, hosts, wine, unpacked, steps=STEPS):
    """The host's output lines for one FMU and FMI version on one platform's binary."""
    folder, fmu = unpacked[name, version]
    binary = folder / "binaries" / BINARY_FOLDERS[version][platform] / (
        name + (".dll" if platform == "win64" else ".so"))
    resources = folder / "resources"
    resources.mkdir(exist_ok=True)  # a native FMU may have none: an empty folder's location
    if platform == "win64":
        dos = lambda path: "Z:" + str(path).replace("/", "\\")
        prefix, env, binary = [wine[0], str(hosts[platform])], wine[1], dos(binary)
        where = "file:///Z:" + resources.as_posix() if version == 2 else dos(resources) + "\\"
    else:
        prefix, env, binary = [str(hosts[platform])], {}, str(binary)  # no Python anywhere
        where = resources.as_uri() if version == 2 else str(resources) + "/"
    token, inputs, outputs, _ = _host_arguments(fmu, version)
    proc = subprocess.run(prefix + [str(version), binary, where, token, str(steps), repr(H), inputs, outputs],
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return proc.stdout.splitlines()


@pytest.fixture(scope="module")
def unpacked(fmus, fmus3, native_all_fmus, scenario_player_fmus, tmp_path_factory):  # noqa: F811
    """{(FMU name, FMI version): (unzipped folder, .fmu)} of the native truck and yaw plane (the
    default build), the scenario player of every kind of signal and the native pneumatics
    (``--runtime native-all``)."""
    from pneumaroll.fmus.builder.build import fmu_file_name
    folders = {}
    built = Path(fmus["TruckMultibody"]).parent  # fmus3 builds the FMI 3.0 FMUs beside them
    chosen = [(name, version, built / fmu_file_name(name, version))
              for name in ("TruckMultibody", "YawPlane") for version in (2, 3)]
    chosen += [("ScenarioPlayer", version, scenario_player_fmus[version]) for version in (2, 3)]
    chosen += [(name, version, native_all_fmus[Path(fmu_file_name(name, version)).stem])
               for name in PNEUMATICS for version in (2, 3)]
    for name, version, fmu in chosen:
        folder = tmp_path_factory.mktemp(f"{name}_fmi{version}")
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(folder)
        folders[name, version] = folder, fmu
    return folders


def _state_lines(lines):
    return [line for line in lines if line.startswith("state ")]


def _ulps_apart(rows_a, rows_b):
    """Each value's distance between two runs' rows, in units in the last place."""
    a, b = np.array(rows_a, dtype=float), np.array(rows_b, dtype=float)
    assert a.shape == b.shape
    return np.abs(a - b) / np.spacing(np.maximum(np.abs(a), np.abs(b)))


def _rows(lines, label):
    return [line.split(":", 1)[1].split() for line in lines if line.startswith(label + " ")]


def _same_bits_on_both(name, version, wine, hosts, unpacked):
    """The linux64 run's step rows, after checking that the win64 run printed the same lines
    and that the replay from the serialised state continued the run to the bit."""
    windows = _run(name, version, "win64", hosts, wine, unpacked)
    linux = _run(name, version, "linux64", hosts, wine, unpacked)
    assert windows == linux  # every output of every step and the state's bytes: the same bits
    steps, replay = _rows(linux, "step"), _rows(linux, "replay")
    _, _, _, n_outputs = _host_arguments(unpacked[name, version][1], version)
    assert len(steps) == STEPS and all(len(row) == n_outputs for row in steps)
    assert replay == steps[STEPS // 2:]  # the deserialised state continues the run to the bit
    assert sum(line.startswith("state ") for line in linux) == 1
    return steps


@pytest.mark.parametrize("version", [2, 3])
def test_the_win64_truck_steps_under_wine_as_the_linux64_one(version, wine, hosts, unpacked):
    steps = _same_bits_on_both("TruckMultibody", version, wine, hosts, unpacked)
    # held at -0.7 g the right wheels of the front and middle axles leave the ground: their
    # loads are zero and those axles' load transfer ratios -1 (the columns in OUTPUTS' order).
    # The front one lifts before the state is taken (measured: step 281), so the restored
    # state carries a contact mode, and the middle one after it (step 919), in the replay.
    columns = list(zip(*([float(x) for x in row] for row in steps)))
    tire_fr, tire_mr, ltr_front, ltr_middle = columns[2], columns[4], columns[-4], columns[-3]
    assert tire_fr[0] > 0.0 and tire_fr[STEPS // 2 - 1] == 0.0 and tire_fr[-1] == 0.0
    assert tire_mr[STEPS // 2 - 1] > 0.0 and tire_mr[-1] == 0.0
    assert ltr_front[0] < 0.0 and ltr_front[-1] == ltr_middle[-1] == -1.0


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", PNEUMATICS)
def test_the_win64_pneumatics_step_under_wine_as_the_linux64_ones(name, version, wine, hosts, unpacked):
    windows = _run(name, version, "win64", hosts, wine, unpacked)
    linux = _run(name, version, "linux64", hosts, wine, unpacked)
    assert _state_lines(windows) == _state_lines(linux)  # the model's state: the same bytes
    for label in ("step", "replay"):
        ulps = _ulps_apart(_rows(windows, label), _rows(linux, label))
        assert ulps.max() <= OUTPUT_ULPS, (label, ulps.max())
    steps, replay = _rows(linux, "step"), _rows(linux, "replay")
    _, _, _, n_outputs = _host_arguments(unpacked[name, version][1], version)
    assert len(steps) == STEPS and all(len(row) == n_outputs for row in steps)
    assert replay == steps[STEPS // 2:]  # the deserialised state continues the run to the bit
    # The held strokes move air: the compressed left springs push more than the extended
    # right ones, and the run changes them (the columns: F first, in corner order).
    first, last = ([float(x) for x in row] for row in (steps[0], steps[-1]))
    assert first[0] > first[1] and last[0] > last[1]
    assert first != last


@pytest.mark.parametrize("version", [2, 3])
def test_the_win64_yaw_plane_steps_under_wine_as_the_linux64_one(version, wine, hosts, unpacked):
    steps = _same_bits_on_both("YawPlane", version, wine, hosts, unpacked)
    # The step steer turns the combination: the tractor's yaw rate (the third output) rises
    # from 0 (measured: 1.1e-5 rad/s after the first step, 0.150 at 1 s) and the trailer's
    # follows it (0.107 at 1 s).
    yaw_rate = [float(row[2]) for row in steps]
    trailer = [float(row[3]) for row in steps]
    assert yaw_rate[0] != 0.0 and abs(yaw_rate[-1]) > abs(yaw_rate[0])
    assert trailer[-1] * yaw_rate[-1] > 0.0


SCENARIO_STEPS = 6000
"""6 s of the scenario player: past every signal's end (the last, a_y's sine, ends at 5.75 s)."""
SIGNAL_ULPS = 2
"""How far apart a played signal may be on the two platforms, in units in the last place of
its largest magnitude over the run: the win64 binary links zig's own ``sin`` and ``tan`` (it
imports no mathematics from the Windows C runtime, so Wine's are not the ones measured) and
the linux64 one calls glibc's; they differ in the last bit on some arguments.  Measured over
the 6000 steps: a_y (a sum of a sine and a tilt table's g tan) at 62 steps, by at most 2 ulp
of its largest magnitude (8.9e-16 m/s2); z_r_fl (a half-sine bump) at 4 steps and z_r_mr (a
sine in a sum) at 18, by 1; the tables and the time grid to the bit."""


@pytest.mark.parametrize("version", [2, 3])
def test_the_win64_scenario_player_plays_under_wine_as_the_linux64_one(version, wine, hosts, unpacked):
    windows = _run("ScenarioPlayer", version, "win64", hosts, wine, unpacked, SCENARIO_STEPS)
    linux = _run("ScenarioPlayer", version, "linux64", hosts, wine, unpacked, SCENARIO_STEPS)
    assert _state_lines(windows) == _state_lines(linux)  # the player's time grid: the same bytes
    for label in ("step", "replay"):
        a, b = (np.array(_rows(lines, label), dtype=float) for lines in (windows, linux))
        scale = np.spacing(np.maximum(np.abs(a), np.abs(b)).max(axis=0))
        assert a.shape == b.shape and (np.abs(a - b) / scale).max() <= SIGNAL_ULPS, label
    steps, replay = _rows(linux, "step"), _rows(linux, "replay")
    assert len(steps) == SCENARIO_STEPS and replay == steps[SCENARIO_STEPS // 2:]
    values = np.array(steps, dtype=float)
    assert np.count_nonzero(values.any(axis=0)) >= 5  # the signals play (z_r_rl is not given)
