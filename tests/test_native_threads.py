"""Instances of the native FMUs share nothing: the truck and the pneumatics (OE, balanced),
several instances of each with other inputs, stepped all at once on threads of a C host
(``tests/native/thread_host.c``, pthreads, an empty environment) and on Python threads through
fmpy (whose ctypes calls release the GIL; FMI 2.0 and FMI 3.0) end, every output of every
step, where each ends stepped alone (docs/native.md "Threads")."""
from __future__ import annotations

import math
import subprocess
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from fmu_host import Instance

HOST_SOURCE = Path(__file__).resolve().parent / "native" / "thread_host.c"
STEPS, H = 1000, 1e-3
# Each instance's held inputs: two trucks under other lateral accelerations (the second lifts
# its front right wheel within the run), the pneumatics under other held strokes and rates.
JOBS = (
    ("TruckMultibody", {"a_y": -1.5}),
    ("TruckMultibody", {"a_y": -6.9}),
    ("PneumaticSuspensionOE", {"x_ml": 0.02, "x_mr": -0.02, "x_rl": 0.02, "x_rr": -0.02}),
    ("PneumaticSuspensionOE", {"x_ml": -0.01, "x_mr": 0.01, "v_rl": 0.05, "v_rr": -0.05}),
    ("PneumaticSuspensionBalanced", {"x_ml": 0.02, "x_mr": -0.02, "x_rl": 0.02, "x_rr": -0.02}),
    ("PneumaticSuspensionBalanced", {"x_ml": 0.03, "x_mr": 0.01}),
)


def _outputs(md):
    return [v for v in md.modelVariables if v.causality == "output"]


@pytest.fixture(scope="module")
def thread_host(tmp_path_factory):
    from pneumaroll.fmus.builder.native_build import compiler, fmi_headers
    exe = tmp_path_factory.mktemp("thread_host") / "thread_host"
    proc = subprocess.run(compiler() + ["-target", "x86_64-linux-gnu", "-O2", "-std=c11", "-Wall",
                                        "-Wextra", "-Werror", "-I", str(fmi_headers()), "-o", str(exe),
                                        str(HOST_SOURCE), "-lpthread", "-ldl"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return exe


def _jobs_file(native_all_fmus, folder):
    """The host's jobs file over the unpacked FMI 2.0 FMUs of :data:`JOBS`."""
    lines = []
    for name, inputs in JOBS:
        fmu = native_all_fmus[name]
        unpacked = folder / name
        if not unpacked.is_dir():
            with zipfile.ZipFile(fmu) as archive:
                archive.extractall(unpacked)
            (unpacked / "resources").mkdir(exist_ok=True)
        md = read_model_description(str(fmu))
        vrs = {v.name: v.valueReference for v in md.modelVariables}
        held = ",".join(f"{vrs[n]}={value!r}" for n, value in inputs.items())
        listed = ",".join(str(v.valueReference) for v in _outputs(md))
        binary = unpacked / "binaries" / "linux64" / f"{name}.so"
        lines.append("\t".join([str(binary), (unpacked / "resources").as_uri(), md.guid, held, listed]))
    path = folder / "jobs.txt"
    path.write_text("\n".join(lines) + "\n")
    return path


def _host_run(thread_host, jobs, mode):
    """The host's per-instance lines ("instance i: hash outputs...") and its wall time."""
    proc = subprocess.run([str(thread_host), str(jobs), str(STEPS), repr(H), mode],
                          capture_output=True, text=True, timeout=300, env={})
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    return [line for line in lines if line.startswith("instance ")], lines[-1]


def test_instances_on_c_threads_give_the_sequential_results(native_all_fmus, thread_host, tmp_path):
    jobs = _jobs_file(native_all_fmus, tmp_path)
    alone, _ = _host_run(thread_host, jobs, "sequential")
    together, wall = _host_run(thread_host, jobs, "threads")
    assert together == alone  # every output of every step (its hash) and the last ones
    assert len(alone) == len(JOBS) and wall.startswith("wall ")
    assert len({line.split()[2] for line in alone}) == len(JOBS)  # other inputs, other runs
    # The host's last outputs are fmpy's (the C host is stepping the FMUs as a host should).
    for line, trace in zip(alone, (_fmpy_trace(native_all_fmus[n], inputs) for n, inputs in JOBS)):
        assert [float(x) for x in line.split()[3:]] == list(trace[-1])


def _fmpy_trace(path, inputs):
    """Every output after each of the steps of one instance with ``inputs`` held."""
    inst = Instance(path, "threads", start=inputs)
    names = [v.name for v in _outputs(inst.md)]
    trace = []
    for _ in range(STEPS):
        inst.step(H)
        trace.append(tuple(inst.get(names)))
    inst.free()
    return trace


def test_instances_on_python_threads_give_the_sequential_results(native_all_fmus):
    runs = [(native_all_fmus[name], inputs) for name, inputs in JOBS]
    alone = [_fmpy_trace(*run) for run in runs]
    with ThreadPoolExecutor(len(runs)) as pool:
        together = list(pool.map(lambda run: _fmpy_trace(*run), runs))
    assert together == alone
    assert len({trace[-1] for trace in alone}) == len(JOBS)
    assert all(math.isfinite(x) for trace in alone for x in trace[-1])
    names = [v.name for v in _outputs(read_model_description(str(runs[1][0])))]
    front_right = [row[names.index("F_tire_fr")] for row in alone[1]]
    assert front_right[0] > 0.0 and front_right[-1] == 0.0  # -6.9 m/s2 lifts that wheel


def _fmi3_run(fmu, start):
    """fmpy's ``simulate_fmu`` of an FMI 3.0 FMU, 1 s in 1 ms steps, every output recorded."""
    from fmpy import simulate_fmu
    outputs = [v.name for v in _outputs(read_model_description(str(fmu)))]
    return simulate_fmu(str(fmu), start_values=start, output=outputs, stop_time=STEPS * H,
                        step_size=H, output_interval=H)


def test_fmi3_instances_on_python_threads_give_the_sequential_results(native_all_fmus):
    """The FMI 3.0 FMUs (arrays for the corners) likewise, through fmpy's ``simulate_fmu``."""
    def strokes(x):
        return {"x": [x, -x, x, -x]}
    runs = [(native_all_fmus["TruckMultibody_fmi3"], {"a_y": -1.5}),
            (native_all_fmus["TruckMultibody_fmi3"], {"a_y": -6.9}),
            (native_all_fmus["PneumaticSuspensionOE_fmi3"], strokes(0.02)),
            (native_all_fmus["PneumaticSuspensionOE_fmi3"], strokes(-0.01)),
            (native_all_fmus["PneumaticSuspensionBalanced_fmi3"], strokes(0.02)),
            (native_all_fmus["PneumaticSuspensionBalanced_fmi3"], strokes(0.03))]
    alone = [_fmi3_run(*run) for run in runs]
    with ThreadPoolExecutor(len(runs)) as pool:
        together = list(pool.map(lambda run: _fmi3_run(*run), runs))
    for a, b in zip(alone, together):
        assert a.dtype.names == b.dtype.names and len(a) == STEPS + 1
        assert all(np.array_equal(a[n], b[n]) for n in a.dtype.names)
    assert not np.array_equal(alone[0]["roll"], alone[1]["roll"])
    assert not np.array_equal(alone[2]["F"], alone[3]["F"])
