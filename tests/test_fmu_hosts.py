"""The FMUs under other hosts: libcosim (libcosimpy), Ecos (ecospy), and a fresh virtual
environment with nothing but fmpy and numpy."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import pneumaroll as P

from ecos_host import ecos_values
from fmu_host import Instance, coupled_run
from libcosim_host import libcosim_roll

H = 1e-3
N = 1000
A_Y = -0.15 * P.G  # right-hand turn as a constant step from t = 0 (an initial value)


@pytest.fixture(scope="module")
def fmpy_roll(fmus):
    """Roll of truck + balanced pneumatics coupled by the fmpy loop in libcosim's order."""
    truck = Instance(fmus["TruckMultibody"], "truck", start={"a_y": A_Y})
    pneu = Instance(fmus["PneumaticSuspensionBalanced"], "pneu")
    roll = coupled_run(truck, pneu, N, H)["roll"]
    truck.free()
    pneu.free()
    return roll


def test_libcosim_matches_fmpy(fmus, fmpy_roll):
    roll = libcosim_roll(fmus["TruckMultibody"], fmus["PneumaticSuspensionBalanced"], H, N, A_Y)
    assert min(roll) < -0.01  # it really rolls (outward, to the left)
    assert max(abs(a - b) for a, b in zip(roll, fmpy_roll)) < 1e-9


def test_ecos_matches_fmpy(fmus, fmpy_roll):
    roll = ecos_values(H, N, fmu_folder=Path(fmus["TruckMultibody"]).parent, a_y=A_Y)
    assert max(abs(a - b) for a, b in zip(roll, fmpy_roll)) < 1e-9


FRESH_SCRIPT = """
# Coupled truck + balanced pneumatics with nothing but fmpy (and numpy for the FMUs).
import importlib.util, json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

def open_fmu(path, name):
    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}

# Where a pneumaroll is installed (the dev environment), import it first: the FMUs must still
# run their bundled copy.
if importlib.util.find_spec("pneumaroll") is not None:
    import pneumaroll  # noqa: F401

folder, H, N, a_y = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
truck, tv = open_fmu(folder + "/TruckMultibody.fmu", "truck")
pneu, pv = open_fmu(folder + "/PneumaticSuspensionBalanced.fmu", "pneu")
truck.setReal([tv["a_y"]], [a_y])
truck.exitInitializationMode()
pneu.exitInitializationMode()
C = ("ml", "mr", "rl", "rr")
XV = [q + "_" + c for q in "xv" for c in C]
F = ["F_" + c for c in C]
roll, force = [], []
for k in range(N):
    xv = truck.getReal([tv[n] for n in XV])
    f = pneu.getReal([pv[n] for n in F])
    pneu.setReal([pv[n] for n in XV], xv)
    truck.setReal([tv[n] for n in F], f)
    truck.doStep(k * H, H)
    pneu.doStep(k * H, H)
    roll.append(truck.getReal([tv["roll"]])[0])
    force.append(f[0])
print(json.dumps({"roll": roll, "F_ml": force,
                  "physics": sorted(m for m in sys.modules
                                  if m.startswith("pneumaroll_physics_") and "." not in m),
                  "host_pneumaroll": importlib.util.find_spec("pneumaroll") is not None,
                  "scipy_loaded": "scipy" in sys.modules}))
"""


@pytest.mark.slow
def test_fresh_venv_with_only_fmpy_and_numpy(python_fmus, tmp_path):
    """A fresh virtual environment (pip install fmpy numpy) runs the coupled Python-runtime FMUs
    and gives exactly the dev environment's numbers; the dev run uses the bundled physics, not
    the installed ``pneumaroll``."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    py = venv / "bin" / "python"
    pip = subprocess.run([str(py), "-m", "pip", "install", "--quiet", "fmpy", "numpy"],
                         capture_output=True, text=True, timeout=600)
    if pip.returncode != 0:
        pytest.skip(f"cannot install fmpy and numpy from PyPI: {pip.stderr.strip()[-300:]}")
    script = tmp_path / "fresh_run.py"
    script.write_text(textwrap.dedent(FRESH_SCRIPT))
    folder = str(Path(python_fmus["TruckMultibody"]).parent)
    args = [str(script), folder, repr(H), "500", repr(A_Y)]
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    runs = {}
    for label, exe in (("fresh", str(py)), ("dev", sys.executable)):
        proc = subprocess.run([exe] + args, capture_output=True, text=True, timeout=300,
                              cwd=tmp_path, env=env)
        assert proc.returncode == 0, f"{label}: {proc.stderr[-2000:]}"
        runs[label] = json.loads(proc.stdout.strip().splitlines()[-1])
    fresh, dev = runs["fresh"], runs["dev"]
    assert not fresh["host_pneumaroll"] and dev["host_pneumaroll"]
    assert not fresh["scipy_loaded"] and not dev["scipy_loaded"]
    assert fresh["physics"] == dev["physics"] and len(fresh["physics"]) == 1
    assert fresh["roll"] == dev["roll"]  # bit-identical
    assert fresh["F_ml"] == dev["F_ml"]
    assert min(fresh["roll"]) < -0.01
    shutil.rmtree(venv, ignore_errors=True)


def test_fmpy_command_line_reads_validates_and_runs_the_truck(fmus, tmp_path):
    """The recipe of docs/hosts.md: ``fmpy info``, ``validate`` and ``simulate`` on our FMU.
    The truck alone stands at its static state: each drive-axle tire carries the airspring's
    static load and its unsprung weight."""
    import csv

    from pneumaroll.constants import G
    from pneumaroll.parameters import TruckParams
    fmpy = str(Path(sys.executable).with_name("fmpy"))
    info = subprocess.run([fmpy, "info", str(fmus["TruckMultibody"])], capture_output=True, text=True)
    assert info.returncode == 0 and "Co-Simulation" in info.stdout and "linux64, win64" in info.stdout
    valid = subprocess.run([fmpy, "validate", str(fmus["TruckMultibody"])], capture_output=True, text=True)
    assert valid.returncode == 0 and "No problems found" in valid.stdout, valid.stdout + valid.stderr
    out = tmp_path / "truck.csv"
    run = subprocess.run([fmpy, "simulate", str(fmus["TruckMultibody"]), "--stop-time", "1",
                          "--output-file", str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    rows = list(csv.DictReader(out.open()))
    p = TruckParams()
    assert float(rows[-1]["time"]) == pytest.approx(1.0)
    for row in (rows[0], rows[-1]):
        assert float(row["F_tire_ml"]) == pytest.approx(p.F0 + p.m_ur * G, rel=1e-9)
        assert abs(float(row["roll"])) < 1e-12


SIMULATE_IN_TURN = """
import sys, fmpy
for path in sys.argv[1:]:
    result = fmpy.simulate_fmu(path, stop_time=0.05, step_size=1e-3)
    print(len(result))
"""


def test_fmus_of_one_build_run_one_after_another_in_fmpy_simulate(fmus):
    """fmpy's ``simulate_fmu`` deletes its unzip folder after each run.  The glue that one FMU
    loaded stays imported from the deleted folder; the next FMU of the same build, whose slave
    module that first one never imported, must still instantiate (it used to fail with
    ``ModuleNotFoundError`` for the scenario player after a pneumatic FMU)."""
    order = ["PneumaticSuspensionOE", "TruckMultibody", "ScenarioPlayer",
             "PneumaticSuspensionBalanced"]
    proc = subprocess.run([sys.executable, "-c", SIMULATE_IN_TURN]
                          + [str(fmus[name]) for name in order],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["51"] * len(order)
