"""Kernels are made per plan: shipped in the FMU at build time, never per parameter set."""
from __future__ import annotations

import subprocess
import sys
import zipfile

import pytest

from pneumaroll.fmus.runtime import bundle

PNEUMATIC = {"PneumaticSuspensionOE": "oe", "PneumaticSuspensionBalanced": "balanced"}


@pytest.mark.parametrize("name", list(PNEUMATIC))
def test_fmu_runs_the_kernels_it_carries(python_fmus, name, tmp_path):
    """The bundled physics of an FMU finds a written kernel module for each shipped plan
    and uses it (its code comes from that file), for any parameter set."""
    with zipfile.ZipFile(python_fmus[name]) as archive:
        archive.extractall(tmp_path)
    resources = tmp_path / "resources"
    phys = bundle.load_bundled(resources, "physics")
    layout = phys.get_layout(PNEUMATIC[name])
    folder = resources / bundle.read_manifest(resources)["physics"] / phys.kernel.GENERATED_PACKAGE
    phys.kernel.add_module_folder(folder)  # as the slave does (FMUs of one build share phys)
    for plan in phys.kernel.shipped_plans(layout):
        path = folder / f"{phys.kernel.module_name(plan)}.py"
        assert path.is_file()
        params = phys.PneumaticParams.for_layout(layout.name, dead_band=0.0031,
                                                 tau_valve=0.02 if plan.has_lag else 0.0,
                                                 transport_delay=bool(plan.delayed_hoses),
                                                 heat_transfer_coefficient=(
                                                     15.0 if plan.has_heat else 0.0))
        net = phys.PneumaticNetwork(layout, params)
        assert net.plan == plan
        assert net.substep.__code__.co_filename.endswith(path.name)


_GROWTH = r"""
import gc, resource, sys
from pneumaroll import OE, BALANCED, PneumaticNetwork, PneumaticParams, PneumaticStepper

def rss_kb():
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmRSS:"))

def run(k, layout):
    params = PneumaticParams.for_layout(layout.name, dead_band=0.002 + 1e-5 * k,
                                        hose_diameter=0.006 + 1e-5 * k, tau_valve=0.01 * (k % 2))
    stepper = PneumaticStepper(PneumaticNetwork(layout, params))
    for i in range(20):
        stepper.step(1e-3, [0.02] * 4, [0.1] * 4)
    return stepper.y[0]

for k in range(4):                      # every plan once, so the baseline holds its kernels
    run(k, OE), run(k, BALANCED)
gc.collect()
before = rss_kb()
for k in range(200):
    run(k, OE if k % 2 else BALANCED)
gc.collect()
print(rss_kb() - before)
"""


def test_memory_of_200_parameter_sets_stays_flat():
    """200 distinct parameter sets in one process (a long-lived sweep worker) add less than
    20 MB: one compiled kernel per plan, none per parameter set."""
    if not sys.platform.startswith("linux"):
        pytest.skip("reads /proc/self/status")
    out = subprocess.run([sys.executable, "-c", _GROWTH], capture_output=True, text=True,
                         check=True)
    growth_kb = int(out.stdout.strip())
    assert growth_kb < 20 * 1024, f"RSS grew by {growth_kb} kB"


def test_kernel_command_prints_the_shipped_module(capsys):
    """``pneumaroll kernel balanced --valve-lag`` prints the module an FMU of that layout
    carries for that plan; an unknown layout is one line and exit code 2."""
    from pneumaroll import BALANCED
    from pneumaroll.kernel import module_text
    from pneumaroll.orchestrator.cli import main
    from pneumaroll.plan import NetworkPlan

    assert main(["kernel", "balanced", "--valve-lag"]) == 0
    printed = capsys.readouterr().out
    assert printed == module_text(NetworkPlan.from_layout(BALANCED, has_lag=True))
    compile(printed, "kernel", "exec")
    assert main(["kernel", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nope" in err
