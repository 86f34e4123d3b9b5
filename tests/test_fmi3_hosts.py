"""The FMI 3.0 FMUs in independent FMI 3.0 hosts: Reference-FMUs' fmusim (a C host, compiled
here when its sources are given), fmu-manipulation-toolbox's FMI 3.0 container, and Ecos
(ecospy), whose FMI 3.0 import transfers scalars but not arrays (measured below; see
docs/hosts.md)."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ecos_host import ecos_values
from fmusim_host import fmusim_binary, run_fmusim
from test_fmi3 import fmus3  # noqa: F401  (the FMI 3.0 FMUs, a session fixture)

from pneumaroll import CORNERS

A_Y = -1.5  # m/s2, a right-hand turn as a constant from t = 0
X_START = [0.02, -0.02, 0.02, -0.02]  # m: ml, rl compressed, mr, rr extended (a roll)
RTOL = 1e-14  # fmusim writes 16 significant digits ("%.16g")


@pytest.fixture(scope="module")
def fmusim():
    exe, why = fmusim_binary()
    if exe is None:
        pytest.skip(why)
    return exe


def test_fmusim_runs_the_fmi3_truck_like_fmpy_and_its_fmi2_sibling(fmusim, fmus, fmus3,
                                                                   tmp_path):
    """Truck alone, a_y as a start value, 1 s in 1 ms steps: fmusim's roll and compression
    array equal fmpy's FMI 3.0 run to the 16 digits fmusim prints, and the FMI 2.0 FMU's
    run in fmusim digit for digit."""
    from fmpy import simulate_fmu
    kw = dict(stop_time=1.0, output_interval=1e-3)
    three = run_fmusim(fmusim, fmus3["TruckMultibody"], tmp_path / "t3.csv",
                       start={"a_y": A_Y}, outputs=["roll", "x"], **kw)
    two = run_fmusim(fmusim, fmus["TruckMultibody"], tmp_path / "t2.csv", start={"a_y": A_Y},
                     outputs=["roll"] + [f"x_{c}" for c in CORNERS], **kw)
    ref = simulate_fmu(str(fmus3["TruckMultibody"]), start_values={"a_y": A_Y},
                       output=["roll", "x"], **kw)
    assert len(three["time"]) == len(ref["time"]) == 1001
    assert three["roll"][-1] < -0.05  # it rolls out of the turn
    np.testing.assert_allclose(three["roll"], ref["roll"], rtol=RTOL, atol=1e-300)
    np.testing.assert_allclose(three["x"], ref["x"], rtol=RTOL, atol=1e-300)
    assert np.array_equal(three["roll"], two["roll"])
    for i, c in enumerate(CORNERS):
        assert np.array_equal(three["x"][:, i], two[f"x_{c}"]), c


@pytest.mark.parametrize("name", ["PneumaticSuspensionOE", "PneumaticSuspensionBalanced"])
def test_fmusim_runs_the_fmi3_pneumatics_like_fmpy_and_its_fmi2_sibling(fmusim, fmus, fmus3,
                                                                        tmp_path, name):
    """A pneumatic FMU alone with a rolled compression array as its start value (fmusim sets
    an array from one space-separated value), 2 s in 1 ms steps: the force array equals fmpy's
    FMI 3.0 run to fmusim's 16 digits and the FMI 2.0 FMU's in fmusim digit for digit; the
    compressed springs push harder than the extended ones."""
    from fmpy import simulate_fmu
    kw = dict(stop_time=2.0, output_interval=1e-3)
    three = run_fmusim(fmusim, fmus3[name], tmp_path / "p3.csv", start={"x": X_START},
                       outputs=["F"], **kw)
    two = run_fmusim(fmusim, fmus[name], tmp_path / "p2.csv",
                     start={f"x_{c}": x for c, x in zip(CORNERS, X_START)},
                     outputs=[f"F_{c}" for c in CORNERS], **kw)
    ref = simulate_fmu(str(fmus3[name]), start_values={"x": X_START}, output=["F"], **kw)
    np.testing.assert_allclose(three["F"], ref["F"], rtol=RTOL)
    for i, c in enumerate(CORNERS):
        assert np.array_equal(three["F"][:, i], two[f"F_{c}"]), c
    end = three["F"][-1]
    assert end[0] > end[1] + 1000 and end[2] > end[3] + 1000  # N


def test_fmusim_with_early_return_gets_a_step_ending_at_the_wheel_lift_off(fmusim, fmus3,
                                                                          tmp_path):
    """fmusim's ``--early-return-allowed``: the truck alone at a_y = -4 m/s2 (its airspring
    forces held) lifts its front right wheel about 0.52 s in; the 0.01 s step that holds it
    returns early there (fmusim records that time), the wheel's load is 0 from then on and
    positive at every grid point before; the grid goes on after it."""
    out = run_fmusim(fmusim, fmus3["TruckMultibody"], tmp_path / "lift.csv", stop_time=0.6,
                     output_interval=0.01, start={"a_y": -4.0}, outputs=["F_tire_fr"],
                     extra=["--early-return-allowed"])
    t, load = out["time"], out["F_tire_fr"]
    off_grid = [i for i, x in enumerate(t) if abs(x * 100 - round(x * 100)) > 1e-6]
    assert len(off_grid) == 1 and 0.5 < t[off_grid[0]] < 0.53, t[off_grid]
    i = off_grid[0]
    assert load[i] == 0.0 and np.all(load[:i] > 0.0) and np.all(load[i:] == 0.0)
    assert len(t) == 62  # 61 grid points and the event


def test_ecos_runs_the_fmi3_truck_alone_like_the_fmi2_one(fmus, fmus3):
    """Ecos's FMI 3.0 import sets and reads scalars: the truck alone with a_y from a parameter
    set rolls as the FMI 2.0 truck does in Ecos, to the bit."""
    folder = Path(fmus3["TruckMultibody"]).parent
    kw = dict(fmu_folder=folder, a_y=A_Y, pneumatics=None)
    three = ecos_values(1e-3, 500, truck=Path(fmus3["TruckMultibody"]).name, **kw)
    two = ecos_values(1e-3, 500, truck=Path(fmus["TruckMultibody"]).name, **kw)
    assert three == two and three[-1] < -0.05


def test_ecos_does_not_transfer_fmi3_arrays(fmus3):
    """Ecos 0.7.2 calls fmi3GetFloat64/fmi3SetFloat64 with nValues = nValueReferences, also
    when a value reference is an array of 4 (traced with gdb: the truck's x and v read as
    ``nvr=2, nValues=2``). The FMU refuses such a call with fmi3Error, as FMI 3.0 requires,
    and Ecos goes on without its values. So a pair connected by its arrays x, v, F is not
    coupled, and a scalar read in the same call as an array is lost too: once the truck's
    roll is read after a step, Ecos reads it together with x and v (``nvr=3, nValues=3``),
    and it stays 0.0. The first step, read before that, equals the truck alone's. When this
    fails, Ecos transfers arrays: update docs/hosts.md."""
    folder = Path(fmus3["TruckMultibody"]).parent
    truck3 = Path(fmus3["TruckMultibody"]).name
    kw = dict(fmu_folder=folder, a_y=A_Y, truck=truck3)
    alone = ecos_values(1e-3, 200, pneumatics=None, **kw)
    pair3 = ecos_values(1e-3, 200, arrays=True,
                        pneumatics=Path(fmus3["PneumaticSuspensionBalanced"]).name, **kw)
    assert pair3[0] == alone[0] != 0.0
    assert all(r == 0.0 for r in pair3[1:]) and all(r < 0.0 for r in alone[1:])


def _container(fmucontainer, folder, fmu_files, links, flags):
    """``pair.fmu`` built by fmucontainer in ``folder`` from ``fmu_files`` (truck first) and
    ``links`` (``(from_port, to_port, truck_to_pneumatics)``), a_y in and roll out."""
    truck, pneu = (Path(p).name for p in fmu_files)
    folder.mkdir()
    for p in fmu_files:
        shutil.copy(p, folder)
    rows = ["rule;from_fmu;from_port;to_fmu;to_port", f"FMU;{truck};;;", f"FMU;{pneu};;;",
            f"INPUT;;a_y;{truck};a_y", f"OUTPUT;{truck};roll;;roll"]
    for port, forward in links:
        src, dst = (truck, pneu) if forward else (pneu, truck)
        rows.append(f"LINK;{src};{port};{dst};{port}")
    (folder / "pair.csv").write_text("\n".join(rows) + "\n")
    proc = subprocess.run([fmucontainer, "-container", "pair.csv:0.001", "-no-auto-input",
                           "-no-auto-output", *flags], cwd=folder, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0 and (folder / "pair.fmu").is_file(), proc.stdout + proc.stderr
    return folder / "pair.fmu"


def test_fmucontainer_couples_the_fmi3_pair_by_its_arrays_like_the_fmi2_pair(fmus, fmus3,
                                                                            tmp_path):
    """fmu-manipulation-toolbox's FMI 3.0 container (``-fmi 3``, a C runtime) links the
    FMI 3.0 truck and balanced pneumatics by their arrays x, v, F (3 links instead of 12):
    run in fmpy, its roll history equals the FMI 2.0 container's of the FMI 2.0 pair to the
    bit."""
    fmucontainer = shutil.which("fmucontainer", path=str(Path(sys.executable).parent))
    if fmucontainer is None:
        pytest.skip("fmu-manipulation-toolbox is not installed")
    from fmpy import simulate_fmu
    names = ("TruckMultibody", "PneumaticSuspensionBalanced")
    three = _container(fmucontainer, tmp_path / "fmi3", [fmus3[n] for n in names],
                       [("x", True), ("v", True), ("F", False)], ["-fmi", "3"])
    two = _container(fmucontainer, tmp_path / "fmi2", [fmus[n] for n in names],
                     [(f"{q}_{c}", q != "F") for c in CORNERS for q in "xvF"], [])
    kw = dict(stop_time=0.5, step_size=1e-3, start_values={"a_y": A_Y}, output=["roll"])
    roll3 = simulate_fmu(str(three), **kw)["roll"]
    roll2 = simulate_fmu(str(two), **kw)["roll"]
    assert len(roll3) == 501 and roll3[-1] < -0.01  # the body rolls: the coupling works
    assert np.array_equal(roll3, roll2)
