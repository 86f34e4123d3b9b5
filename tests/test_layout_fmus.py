"""FMUs of layout files: built like the built-in ones (kernels at build time, modelDescription
from the interface table), named by their content, reproducible, compliant (fmpy validate,
fmutool's FMI checks, a bare C host, fmpy's own simulate_fmu), and runnable wherever a
layout is accepted."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

import pneumaroll as P
from pneumaroll.fmus.builder.build import FMUS
from pneumaroll.fmus.builder.layout_fmu import build_layout_fmu, layout_digest, model_name
from pneumaroll.orchestrator import run
from pneumaroll.layout import BUILTIN_DIR
from pneumaroll.orchestrator.inputs.layout_files import read_layout

from fmu_host import Instance, unpacked

REPO = Path(__file__).resolve().parent.parent
from conftest import EXAMPLE_LAYOUT as EXAMPLE


@pytest.fixture(scope="module")
def example():
    return read_layout(EXAMPLE)


@pytest.fixture(scope="module")
def fmu_dir(layout_fmu_dir):
    return layout_fmu_dir


@pytest.fixture(scope="module")
def example_fmu(fmu_dir, example):
    return fmu_dir / f"{model_name(example)}.fmu"


def test_model_name_and_guid_follow_the_content(example, example_fmu, fmus):
    assert model_name(example) == f"PneumaticSuspension_balanced_aux_{layout_digest(example)}"
    md, _ = unpacked(example_fmu)
    assert md.modelName == model_name(example)
    other = P.Layout.from_dict({**example.to_dict(), "hoses": [
        {**h, "length": h["length"] * 2} for h in example.to_dict()["hoses"]]})
    assert model_name(other) != model_name(example)
    assert md.guid != unpacked(fmus["PneumaticSuspensionBalanced"])[0].guid
    # Its variables are those of its interface table: one net flow per valve, the totals.
    names = {v.name for v in md.modelVariables}
    assert {v.name for v in P.interface.pneumatic_interface(example).variables} <= names


def test_same_file_same_bytes_and_builtin_files_give_the_builtin_fmus(example, example_fmu,
                                                                      tmp_path, fmus):
    again = build_layout_fmu(read_layout(EXAMPLE), tmp_path)
    assert again.read_bytes() == example_fmu.read_bytes()
    # The built-in layouts read from their files build exactly the FMUs of the build's table.
    oe = build_layout_fmu(read_layout(BUILTIN_DIR / "oe.toml"), tmp_path)
    assert oe.name == "PneumaticSuspensionOE.fmu"
    assert oe.read_bytes() == Path(fmus["PneumaticSuspensionOE"]).read_bytes()


def test_kernels_are_generated_at_build_time(example, python_fmus, tmp_path):
    """As many kernel modules (with their bytecode and their compiled libraries for linux64
    and win64) as the balanced FMU carries of its own."""
    def kernels(path, layout, suffix):
        with zipfile.ZipFile(path) as archive:
            return [n for n in archive.namelist()
                    if f"/generated/kernel_{layout}_" in n and n.endswith(suffix)]
    from pneumaroll.fmus.builder.layout_fmu import build_layout_fmu
    example_fmu = build_layout_fmu(example, tmp_path, runtime="python")  # the kernels it ships
    ours = kernels(example_fmu, "balanced_aux", ".py")
    assert len(ours) == len(kernels(python_fmus["PneumaticSuspensionBalanced"], "balanced", ".py")) > 0
    with zipfile.ZipFile(example_fmu) as archive:
        assert sum("kernel_balanced_aux_" in n and n.endswith(".pyc") for n in archive.namelist()) == len(ours)
    for module in ours:
        for library in ("_linux64.so", "_win64.dll"):
            assert module[:-3] + library in kernels(example_fmu, "balanced_aux", library)


def test_fmpy_validate_and_fmutool_check(example_fmu):
    assert validate_fmu(str(example_fmu)) == []
    fmutool = shutil.which("fmutool", path=str(Path(sys.executable).parent))
    if fmutool is None:
        pytest.skip("fmu-manipulation-toolbox is not installed")
    proc = subprocess.run([fmutool, "-input", str(example_fmu), "-check"], capture_output=True,
                          text=True, timeout=300)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text
    assert "compliant with FMI-2.0" in text and "No semantic error" in text, text
    assert "ERROR" not in text and "WARNING" not in text, text


SIMULATE = """
import json, sys
import numpy as np
from fmpy import simulate_fmu
res = simulate_fmu(sys.argv[1], stop_time=1.0, step_size=1e-3)
print(json.dumps({name: [float(np.min(res[name])), float(np.max(res[name])), float(res[name][-1])]
                  for name in res.dtype.names}))
"""


def test_simulate_fmu_holds_the_design_state(example_fmu, example):
    """fmpy's own simulate_fmu, nothing of pneumaroll's master: at rest the four forces stay
    the static load and no air enters or leaves.  In a process of its own: simulate_fmu deletes
    the folder it unpacked the FMU into, and an FMU of the same build instantiated later in
    that process would find its bundled physics loaded from there."""
    proc = subprocess.run([sys.executable, "-c", SIMULATE, str(example_fmu)], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    F0 = P.PneumaticParams(**example.defaults).F0
    for c in P.CORNERS:
        lo, hi, _ = res[f"F_{c}"]
        assert max(abs(lo - F0), abs(hi - F0)) < 1e-6 * F0
    assert res["m_tank_used"][2] == 0.0 and res["m_vented"][2] == 0.0


def test_bare_c_host_matches_fmpy(example_fmu, tmp_path):
    """The project's C host (no Python in its environment) runs the layout FMU: 1 s with the
    middle-left spring compressed 2 cm; the force equals fmpy's to the bit."""
    from test_native_binary import _compile_c_host
    exe = _compile_c_host(tmp_path)
    md, _ = unpacked(example_fmu)
    folder = tmp_path / "unzipped"
    with zipfile.ZipFile(example_fmu) as archive:
        archive.extractall(folder)
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    x = 0.02
    inst = Instance(example_fmu, "fmpy", start={"x_ml": x})
    for _ in range(1000):
        inst.step(1e-3)
    expected = inst.get(["F_ml"])[0]
    inst.free()
    args = [str(exe), str(folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"),
            (folder / "resources").as_uri(), md.guid, str(vrs["x_ml"]), str(vrs["F_ml"]), repr(x)]
    blas = {k: v for k, v in os.environ.items() if k.startswith("OPENBLAS_")}
    proc = subprocess.run(args + ["main"], capture_output=True, text=True, timeout=300, env=blas)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    values = [float(line.split("=")[1].split()[0]) for line in proc.stdout.splitlines()
              if "roll(1 s)" in line]  # the host's label; here the force F_ml [N]
    assert values == [expected]
    assert expected > P.PneumaticParams(**read_layout(EXAMPLE).defaults).F0  # compressed: more force


def test_runs_from_a_file_a_layout_and_the_builtin_files_are_the_builtin_runs(fmu_dir, example):
    kw = dict(stop_time=3.0, fmu_dir=str(fmu_dir))
    by_name = run("cornering", layout="oe", **kw)
    by_file = run("cornering", layout=str(BUILTIN_DIR / "oe.toml"), **kw)
    assert by_file.metadata["layout"] == "oe"
    assert np.array_equal(by_name.data, by_file.data)  # to the bit
    from_file = run("cornering", layout=str(EXAMPLE), **kw)
    from_object = run("cornering", layout=example, **kw)
    assert from_file.metadata["layout"] == "balanced_aux"
    assert np.array_equal(from_file.data, from_object.data)
    balanced = run("cornering", layout="balanced", **kw)
    # The reservoirs soften the springs under roll: the example rolls more than balanced.
    assert from_file["truck.roll"].min() < balanced["truck.roll"].min()


def test_monolithic_reference_of_a_layout_file_agrees_with_its_fmu(fmu_dir):
    kw = dict(stop_time=3.0)
    cosim = run("cornering", layout=str(EXAMPLE), fmu_dir=str(fmu_dir), **kw)
    mono = run("cornering", layout=str(EXAMPLE), algorithm="monolithic", **kw)
    roll_c, roll_m = cosim["truck.roll"], mono["truck.roll"]
    assert np.max(np.abs(roll_c - roll_m)) < 0.02 * np.max(np.abs(roll_m))


def test_builtin_fmu_rows_are_unchanged():
    assert [FMUS[n][2]["layout_name"] for n in ("PneumaticSuspensionOE",
                                               "PneumaticSuspensionBalanced")] == ["oe", "balanced"]


def test_export_ssp_of_a_layout_file_carries_its_fmu(fmu_dir, example, tmp_path):
    from pneumaroll.orchestrator.ssp.export import export_ssp
    out = export_ssp("cornering", str(EXAMPLE), tmp_path / "aux.ssp", fmu_dir=str(fmu_dir))
    with zipfile.ZipFile(out) as archive:
        names = archive.namelist()
        ssd = archive.read("SystemStructure.ssd").decode()
    assert f"resources/{model_name(example)}.fmu" in names
    assert "balanced_aux" in ssd
    # Run back from the package: the layout comes from the FMU it carries.  In a process of its
    # own: a package's scenario FMU run here would stay loaded from its deleted temporary
    # folder for the packages later tests run in this process.
    from pneumaroll.orchestrator.ssp.execute import describe_package
    assert describe_package(out)[1] == "balanced_aux"
    proc = subprocess.run([sys.executable, "-m", "pneumaroll.orchestrator.cli", "run", str(out),
                           "--stop-time", "1", "--out", str(tmp_path / "run"), "--no-plots",
                           "--quiet"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["settings"]["layout"] == "balanced_aux"
    assert summary["parameters"]["pneumatics"]["dead_band"] == example.defaults["dead_band"]


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_a_layout_fmu_build_says_what_it_builds_before_it_starts(example, monkeypatch, caplog,
                                                                 tmp_path, fmi_version):
    """One progress line naming the FMU, the layout and the folder, logged before the build
    (about 12 s, or minutes where its kernels are compiled for the first time)."""
    import logging
    from pneumaroll.fmus.builder import layout_fmu
    said = []

    def build(name, out_dir, h=None, row=None, **kw):
        said.append(caplog.text)
        return Path(out_dir) / f"{name}.fmu"
    monkeypatch.setattr(layout_fmu, "build_fmu", build)
    with caplog.at_level(logging.INFO, logger="pneumaroll.build"):
        build_layout_fmu(example, tmp_path, fmi_version=fmi_version)
    suffix = "_fmi3" if fmi_version == 3 else ""
    assert len(said) == 1 and f"building {model_name(example)}{suffix}.fmu" in said[0]
    assert "layout 'balanced_aux'" in said[0] and str(tmp_path) in said[0]
