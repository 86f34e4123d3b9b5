"""Reliability: bad input, failing FMUs and untrusted files."""
import json
import math
import os
import random
import signal
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest

from pneumaroll.interface import ALL_CORNERS
from pneumaroll.layout import CORNERS
from pneumaroll.orchestrator.engine.fmu import FMUError, FMUInstance, check_archive

H = 1e-3


def pneumaroll(*args):
    return subprocess.run([sys.executable, "-m", "pneumaroll.orchestrator.cli", *args],
                          capture_output=True, text=True, timeout=600)


def _bad_number(rng):
    return rng.choice([math.nan, math.inf, -math.inf, 1e300, -1e300])


def _bad_pneumatic_inputs(rng):
    """x (4) and v (4) with at least one value that must be refused."""
    x = [rng.uniform(-0.05, 0.05) for _ in CORNERS]
    v = [rng.uniform(-0.2, 0.2) for _ in CORNERS]
    i = rng.randrange(4)
    kind = rng.choice(["nan-x", "nan-v", "jounce", "rebound", "rate"])
    if kind == "nan-x":
        x[i] = _bad_number(rng)
    elif kind == "nan-v":
        v[i] = _bad_number(rng)
    elif kind == "jounce":      # volume not positive: beyond the bump stop
        x[i] = rng.choice([0.3, 0.5, 2.0, 1e6])
    elif kind == "rebound":     # area not positive: x < -1/k
        x[i] = rng.choice([-1.3, -5.0, -1e6])
    else:                       # the step's end leaves the stroke
        v[i] = rng.choice([400.0, -2000.0, 1e9])
    return x + v


def _bad_truck_inputs(rng):
    F = [23353.16 + rng.uniform(-2e3, 2e3) for _ in CORNERS]
    a_y = [rng.uniform(-1.5, 1.5)]
    z_r = [rng.uniform(-0.01, 0.01) for _ in range(6)]
    u = F + a_y + z_r
    i = rng.randrange(len(u))
    u[i] = rng.choice([_bad_number(rng), 1e8, -1e9, 1e12]) if i < 4 else (
        rng.choice([_bad_number(rng), 200.0, -1e4]) if i == 4 else rng.choice([_bad_number(rng), 5.0, -1e6]))
    return u


PNEUMATIC_INPUTS = [f"x_{c}" for c in CORNERS] + [f"v_{c}" for c in CORNERS]
TRUCK_INPUTS = [f"F_{c}" for c in CORNERS] + ["a_y"] + [f"z_r_{c}" for c in ALL_CORNERS]

BAD_PNEUMATIC_PARAMS = {
    "V0": [-0.01, 0.0, math.nan, math.inf], "dead_band": [-1e-3, -1.0, math.nan],
    "critical_ratio": [0.0, 1.0, 1.5, -0.2, math.nan], "hose_diameter": [0.0, -0.006, -math.inf],
    "n": [0.0, -1.4], "A0": [0.0, -0.05], "x_ramp": [0.0, -0.01], "max_substep": [0.0, -1e-3],
    "tank_pressure_gauge": [-2e5, math.nan], "laminar_ratio": [0.3, 1.0], "T0": [0.0, -10.0],
    "valve_area_supply": [-1e-6], "valve_area_exhaust": [-1e-7],
    "substep_tolerance": [-1e-6, 1e-13, 0.5, math.nan],
}
BAD_TRUCK_PARAMS = {
    "m": [0.0, -1.0, math.nan], "I_r": [0.0, -5.0], "I_p": [-1.0], "k_f": [0.0, -1e5],
    "c_f": [-1.0], "c_r": [-10.0, math.nan], "m_ur": [0.0], "k_tr": [-1.0, math.inf], "a": [0.0],
    "d": [-1.9], "r_phi": [-1.0, math.nan], "k_aux_roll": [-1.0], "F0": [0.0, -23353.0],
}


def _fuzz(path, inputs, make_bad, bad_params, rng, n_inputs=500, n_params=100):
    """Feed bad inputs to one live instance and bad parameter sets to fresh instances."""
    inst = FMUInstance(path, "fuzzed")
    inst.setup(0.0, 1000.0)
    inst.exit_initialization()
    port_in = inst.port(inputs)
    outputs = [v.name for v in inst.md.modelVariables if v.causality == "output"]
    port_out = inst.port(outputs)
    valid = inst.get(inst.port(inputs))  # the start values: a valid input set
    refused = {"discard": 0, "error": 0}
    t = 0.0
    for k in range(n_inputs):
        inst.set(port_in, make_bad(rng))
        try:  # reading outputs with bad inputs may be refused too, but must not crash
            inst.get(port_out)
        except FMUError as exc:
            assert exc.status in ("error", "discard")
        with pytest.raises(FMUError) as caught:
            inst.do_step(t, H)
        assert caught.value.status in ("discard", "error"), caught.value
        assert any(n in caught.value.reason for n in inputs), caught.value  # names the variable
        refused[caught.value.status] += 1
        inst.set(port_in, valid)
        if k % 50 == 0:  # the instance still steps with valid input
            inst.do_step(t, H)
            t += H
    inst.do_step(t, H)
    after = inst.get(port_out)
    assert all(math.isfinite(v) for v in after)
    inst.free()

    names = list(bad_params)
    for k in range(n_params):
        chosen = rng.sample(names, rng.randint(1, 3))
        params = {n: rng.choice(bad_params[n]) for n in chosen}
        inst = FMUInstance(path, f"bad-params-{k}")
        inst.setup(0.0, 10.0, params)
        with pytest.raises(FMUError) as caught:
            inst.exit_initialization()
        assert any(n in caught.value.reason for n in chosen), (params, caught.value)
        inst.free()
    return refused, after


@pytest.mark.parametrize("name", ["PneumaticSuspensionOE", "PneumaticSuspensionBalanced", "TruckMultibody"])
def test_fuzzing_bad_inputs_and_parameters(fmus, name):
    rng = random.Random(hash(name) & 0xFFFF)
    if name == "TruckMultibody":
        refused, after = _fuzz(fmus[name], TRUCK_INPUTS, _bad_truck_inputs, BAD_TRUCK_PARAMS, rng)
    else:
        refused, after = _fuzz(fmus[name], PNEUMATIC_INPUTS, _bad_pneumatic_inputs, BAD_PNEUMATIC_PARAMS, rng)
    assert sum(refused.values()) == 500
    # A valid instance created after all that runs normally: static state stays static.
    inst = FMUInstance(fmus[name], "after-fuzz")
    inst.setup(0.0, 1.0)
    inst.exit_initialization()
    out_names = [v.name for v in inst.md.modelVariables if v.causality == "output"]
    port = inst.port(out_names)
    start = inst.get(port)
    for k in range(100):
        inst.do_step(k * H, H)
    assert inst.get(port) == start
    inst.free()


# ------------------------------------------------------------------ failing third-party FMU
def test_fmu_raising_at_3s_stops_the_run_cleanly(third_party_fmu, fmus, tmp_path):
    out = tmp_path / "run"
    proc = pneumaroll("run", "cornering", "--layout", "oe",
                      "--pneumatics-fmu", str(third_party_fmu("failing")),
                      "--fmu-dir", str(fmus["TruckMultibody"].parent), "--out", str(out), "--quiet")
    assert proc.returncode == 1
    first = proc.stderr.strip().splitlines()[0]
    assert "'pneumatics'" in first and "t = 3 s" in first and "test failure injected" in first
    assert "Traceback" not in proc.stderr
    assert not (out / "result.csv").exists()
    from fmpy.util import read_csv
    data = read_csv(str(out / "result.partial.csv"))
    assert data["time"][-1] == pytest.approx(3.0)
    assert np.all(np.diff(data["time"]) > 0)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "test failure injected" in summary["message"]
    assert summary["failed_at_s"] == pytest.approx(3.0)


# ------------------------------------------------------------------------ untrusted files
def _copy_with(src, dst, rename=None, extra=None):
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml" and rename:
                data = data.replace(*rename)
            zout.writestr(item, data)
        for name, data in (extra or {}).items():
            zout.writestr(name, data)
    return dst


@pytest.mark.parametrize("entry", ["../escaped.txt", "/absolute.txt", "resources/../../up.txt", "C:/windows.txt"])
def test_unsafe_archive_entries_are_refused(fmus, tmp_path, entry):
    bad = _copy_with(fmus["TruckMultibody"], tmp_path / "unsafe.fmu", extra={entry: b"x"})
    with pytest.raises(FMUError, match="unsafe entry name"):
        check_archive(bad)
    proc = pneumaroll("run", "static", "--layout", "oe", "--truck-fmu", str(bad), "--out", str(tmp_path / "o"),
                      "--fmu-dir", str(fmus["TruckMultibody"].parent))
    assert proc.returncode == 2 and "unsafe entry name" in proc.stderr
    assert not (tmp_path.parent / "escaped.txt").exists()


def test_oversized_archive_is_refused(fmus, tmp_path):
    with pytest.raises(FMUError, match="unpacks to .* more than the limit"):
        check_archive(fmus["TruckMultibody"], max_unpacked_bytes=10_000)
    bomb = tmp_path / "bomb.fmu"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription/>")
        with z.open("resources/zeros.bin", "w", force_zip64=True) as f:
            block = bytes(1 << 20)
            for _ in range(1100):  # 1.1 GiB of zeros, a few MB compressed
                f.write(block)
    proc = pneumaroll("run", "static", "--layout", "oe", "--truck-fmu", str(bomb),
                      "--fmu-dir", str(fmus["TruckMultibody"].parent), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2 and "more than the limit" in proc.stderr


def test_fmu_missing_a_coupling_variable_is_refused_by_name(fmus, tmp_path):
    bad = _copy_with(fmus["PneumaticSuspensionOE"], tmp_path / "no_F_rr.fmu", rename=(b'name="F_rr"', b'name="F_rx"'))
    proc = pneumaroll("run", "static", "--layout", "oe", "--pneumatics-fmu", str(bad),
                      "--fmu-dir", str(fmus["TruckMultibody"].parent), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2
    assert "F_rr" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_not_an_fmu_is_refused(fmus, tmp_path):
    junk = tmp_path / "junk.fmu"
    junk.write_bytes(b"this is not a zip")
    proc = pneumaroll("run", "static", "--layout", "oe", "--truck-fmu", str(junk),
                      "--fmu-dir", str(fmus["TruckMultibody"].parent))
    assert proc.returncode == 2 and "not a zip" in proc.stderr


# ------------------------------------------------------------------------- atomic writes
WRITER = """
import sys, numpy as np
from pneumaroll.orchestrator.records import storage
from pneumaroll.results import SimulationResult
t = np.arange(400001) * 1e-3
r = SimulationResult.from_columns(t, {f"s{i}": np.sin(t + i) for i in range(4)})
print("start", flush=True)
storage.write_csv(sys.argv[1], r)
"""


def test_sigkill_mid_write_leaves_no_complete_looking_result(tmp_path):
    """Kill writers at several moments; whenever a result.csv exists it is complete, and at
    least one kill landed mid-write (the temporary file was there)."""
    target = tmp_path / "result.csv"
    killed_mid_write = 0
    for delay in (0.05, 0.2, 0.5, 1.0):
        target.unlink(missing_ok=True)
        proc = subprocess.Popen([sys.executable, "-c", WRITER, str(target)], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "start"
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        if target.exists():  # the rename happened: then the file is complete
            lines = target.read_text().splitlines()
            assert len(lines) == 400002 and lines[-1].startswith("400")
        leftovers = [p for p in tmp_path.iterdir() if p.name != "result.csv"]
        assert all(p.name.startswith(".result.csv.") for p in leftovers)  # only hidden temp files
        killed_mid_write += bool(leftovers) and not target.exists()
        for p in leftovers:
            p.unlink()
    assert killed_mid_write >= 1


def test_atomic_writes_give_the_mode_of_an_ordinary_new_file(tmp_path):
    """The temporary file is private (mkstemp: 0600); the result it becomes is not."""
    import stat

    from pneumaroll.orchestrator.records import storage

    mask = os.umask(0o022)
    try:
        storage.write_text(tmp_path / "summary.txt", "x\n")
        os.umask(0o077)
        storage.write_text(tmp_path / "private.txt", "x\n")
    finally:
        os.umask(mask)
    assert stat.S_IMODE(os.stat(tmp_path / "summary.txt").st_mode) == 0o644
    assert stat.S_IMODE(os.stat(tmp_path / "private.txt").st_mode) == 0o600


def test_parameters_of_a_swapped_in_fmu_are_checked_by_that_fmu(third_party_fmu, fmus, tmp_path):
    proc = pneumaroll("run", "static", "--layout", "oe",
                      "--pneumatics-fmu", str(third_party_fmu("failing")), "--set", "pneumatics.V0=0.01",
                      "--fmu-dir", str(fmus["TruckMultibody"].parent),
                      "--out", str(tmp_path / "o"))
    assert proc.returncode == 2
    assert "PneumarollTestFailingPneumatics.fmu has no parameter 'V0'" in proc.stderr
