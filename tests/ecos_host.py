"""Ecos (``ecospy``) as a host for the FMU tests: a variable after each step of a run in a
subprocess.

Ecos needs ``libtbb.so.12`` from the ``tbb`` wheel on the dynamic loader's path, which the
loader reads only at process start; even importing ``ecospy`` fails without it.  So this file
is both the helper the tests import (:func:`ecos_values`, which skips the test when Ecos cannot
run here) and the script it runs (``python ecos_host.py ...``), which prints the values as JSON.
"""
from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

from pneumaroll.layout import CORNERS
from pneumaroll.orchestrator.ssp.profile import PARAMETER_SET


def tbb_lib_dir():
    """The folder holding libtbb.so.12 from the ``tbb`` wheel, or None."""
    for folder in (Path(sys.prefix) / "lib", Path(sys.base_prefix) / "lib"):
        if list(folder.glob("libtbb.so.12*")):
            return folder
    return None


def ecos_values(H, N, variable="truck::roll", ssp=None, fmu_folder=None, a_y=0.0,
                parameter_set=PARAMETER_SET, timeout=300,
                pneumatics="PneumaticSuspensionBalanced.fmu", truck="TruckMultibody.fmu",
                arrays=False):
    """The value of ``variable`` after each of the N steps of H [s] of an Ecos run.

    Parameters
    ----------
    H : float
        Communication step [s].
    N : int
        Number of steps.
    variable : str
        ``instance::variable`` to read, a real.
    ssp : path-like, optional
        An SSP package.
    fmu_folder : path-like, optional
        Without ``ssp``: the folder whose truck and balanced pneumatic FMUs are connected here,
        with a parameter set :data:`PARAMETER_SET` that sets the truck's ``a_y``.
    a_y : float
        With ``fmu_folder``: the truck's lateral acceleration [m/s2], an initial value.
    parameter_set : str or None
        The parameter set named at initialisation (None: none; Ecos then applies none).
    timeout : float
        Seconds the subprocess may take.
    pneumatics : str or None
        With ``fmu_folder``: the file name of the pneumatic FMU connected to the truck (None:
        the truck alone).
    truck : str
        With ``fmu_folder``: the file name of the truck FMU.
    arrays : bool
        With ``fmu_folder``: connect the FMI 3.0 arrays ``x``, ``v``, ``F`` instead of the
        scalars ``x_ml`` ... ``F_rr``.
    """
    import pytest
    if importlib.util.find_spec("ecospy") is None:
        pytest.skip("ecospy not installed (pip install ecospy tbb)")
    lib = tbb_lib_dir()
    if lib is None:
        pytest.skip("ecospy needs libtbb.so.12 from the 'tbb' wheel (pip install tbb)")
    run = {"H": H, "N": N, "variable": variable, "ssp": None if ssp is None else str(ssp),
           "fmu_folder": None if fmu_folder is None else str(fmu_folder), "a_y": a_y,
           "parameter_set": parameter_set, "pneumatics": pneumatics, "truck": truck,
           "arrays": arrays}
    env = dict(os.environ, LD_LIBRARY_PATH=f"{lib}:{os.environ.get('LD_LIBRARY_PATH', '')}")
    proc = subprocess.run([sys.executable, __file__, json.dumps(run)], env=env,
                          capture_output=True, text=True, timeout=timeout)
    if proc.returncode < 0:
        # Killed by a signal with nothing on stderr: seen once in a CI run of the default
        # suite and not again in 80 runs (also under load).  Said out loud and run once more;
        # a second one fails the test.
        import warnings
        warnings.warn(f"the Ecos subprocess died by signal {-proc.returncode}; running it again")
        proc = subprocess.run([sys.executable, __file__, json.dumps(run)], env=env,
                              capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:], proc.stdout[-500:])
    values = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(values) == N
    return values


def _connect_pair(ss, folder, a_y, pneumatics, truck, arrays):
    """Truck and the pneumatics ``pneumatics`` (file names) of ``folder`` in ``ss``,
    connected by their x, v and F ports (the arrays or the scalars), with the truck's ``a_y``
    in the parameter set."""
    ss.add_model("truck", f"{folder}/{truck}")
    ss.add_parameter_set(PARAMETER_SET, {"truck::a_y": a_y})
    if pneumatics is None:
        return
    ss.add_model("pneu", f"{folder}/{pneumatics}")
    if arrays:
        for q in "xv":
            ss.make_real_connection(f"truck::{q}", f"pneu::{q}")
        ss.make_real_connection("pneu::F", "truck::F")
        return
    for c in CORNERS:
        for q in "xv":
            ss.make_real_connection(f"truck::{q}_{c}", f"pneu::{q}_{c}")
        ss.make_real_connection(f"pneu::F_{c}", f"truck::F_{c}")


def _values(H, N, variable, ssp, fmu_folder, a_y, parameter_set, pneumatics, truck, arrays):
    """In the subprocess: what :func:`ecos_values` returns."""
    from ecospy import EcosSimulation, EcosSimulationStructure
    with contextlib.ExitStack() as stack:
        if ssp is not None:
            sim = stack.enter_context(EcosSimulation(ssp_path=ssp, step_size=H))
        else:
            ss = stack.enter_context(EcosSimulationStructure())
            _connect_pair(ss, fmu_folder, a_y, pneumatics, truck, arrays)
            sim = stack.enter_context(EcosSimulation(structure=ss, step_size=H))
        sim.init(parameter_set=parameter_set)
        values = []
        for _ in range(N):
            sim.step()
            values.append(sim.get_real(variable))
        sim.terminate()
    return values


if __name__ == "__main__":
    print(json.dumps(_values(**json.loads(sys.argv[1]))))
