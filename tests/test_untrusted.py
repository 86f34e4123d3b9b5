"""Untrusted input: SSP packages written by an adversary, and ``--out`` pointed at a user's
own folder.  Nothing may be written outside the folders pneumaroll made, nothing of the user's
deleted, and every refusal is one line (docs/reliability.md, docs/ssp.md)."""
from __future__ import annotations

import os
import re
import stat
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

import pneumaroll as P
from pneumaroll.orchestrator.cli import main
from pneumaroll.orchestrator.engine.fmu import cleanup_extracted
from pneumaroll.orchestrator.records.outdir import MARKER, OutputError, OutputFolder
from pneumaroll.orchestrator.records.safe_names import folder_name
from pneumaroll.orchestrator.ssp import SspError
from pneumaroll.orchestrator.ssp.members import read_member
from pneumaroll.orchestrator.ssp.execute import run_package

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}


def files_under(folder):
    return sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*"))


def folder_state(folder):
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(Path(folder).rglob("*"))}


def _ssd(truck="chassis", air="air", truck_source="resources/t.fmu",
         air_source="resources/p.fmu", stop="1.0", step="0.001", extra=""):
    conns = [("T", f"{q}_{c}", "A", f"{q}_{c}") for q in "xv" for c in P.CORNERS] + \
            [("A", f"F_{c}", "T", f"F_{c}") for c in P.CORNERS]
    names = {"T": truck, "A": air}

    def esc(text):
        # "&#...;" is kept: a character reference survives attribute normalisation.
        return re.sub(r"&(?!#)", "&amp;", text).replace('"', "&quot;").replace("<", "&lt;")

    conn = "".join(f'<ssd:Connection startElement="{esc(names[a])}" startConnector="{b}" '
                   f'endElement="{esc(names[c])}" endConnector="{d}"/>' for a, b, c, d in conns)

    def connectors(role):
        kinds = sorted({(b, "output") for a, b, _, _ in conns if a == role}
                       | {(d, "input") for _, _, c, d in conns if c == role})
        return "".join(f'<ssd:Connector name="{n}" kind="{k}"><ssc:Real/></ssd:Connector>'
                       for n, k in kinds)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="{NS['ssd']}" xmlns:ssc="{NS['ssc']}"
    xmlns:ssv="{NS['ssv']}" xmlns:osp="{NS['osp']}" version="1.0" name="hostile">
 <ssd:System name="rig"><ssd:Elements>
  <ssd:Component name="{esc(truck)}" type="application/x-fmu-sharedlibrary" source="{esc(truck_source)}">
   <ssd:Connectors>{connectors("T")}</ssd:Connectors></ssd:Component>
  <ssd:Component name="{esc(air)}" type="application/x-fmu-sharedlibrary" source="{esc(air_source)}">
   <ssd:Connectors>{connectors("A")}</ssd:Connectors></ssd:Component>{extra}
 </ssd:Elements><ssd:Connections>{conn}</ssd:Connections></ssd:System>
 <ssd:DefaultExperiment startTime="0" stopTime="{stop}"><ssd:Annotations>
  <ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>
   <osp:FixedStepAlgorithm baseStepSize="{step}"/></osp:Algorithm></ssc:Annotation>
 </ssd:Annotations></ssd:DefaultExperiment>
</ssd:SystemStructureDescription>"""


def _package(fmus, path, ssd=None, members=None, symlink=None, duplicate=None):
    """A hand-made package; ``members`` ``{name: bytes or FMU name}`` replace the default FMU
    members; ``symlink`` a member name stored as a link; ``duplicate`` a name stored twice."""
    members = members if members is not None else {"resources/t.fmu": "TruckMultibody",
                                                   "resources/p.fmu": "PneumaticSuspensionOE"}
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("SystemStructure.ssd", ssd if ssd is not None else _ssd())
        for name, data in members.items():
            if isinstance(data, str):
                data = Path(fmus[data]).read_bytes()
            archive.writestr(name, data)
        if symlink:
            info = zipfile.ZipInfo(symlink)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            archive.writestr(info, "/etc/passwd")
        if duplicate:
            with pytest.warns(UserWarning):
                archive.writestr(duplicate, b"second")
    return path


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """A private temporary directory, and a folder 'outside' that must stay empty."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    outside = tmp_path / "outside"
    outside.mkdir()
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _hostile(fmus, sandbox):
    outside = sandbox / "outside"
    truck = Path(fmus["TruckMultibody"]).read_bytes()
    air = Path(fmus["PneumaticSuspensionOE"]).read_bytes()
    return {
        # The case of the report: the component name as a folder, the source's basename after.
        "absolute": dict(ssd=_ssd(truck=str(outside / "authorized"), truck_source="resources/keys"),
                         members={"resources/keys": truck, "resources/p.fmu": air}),
        "absolute-pneumatics": dict(ssd=_ssd(air=str(outside / "air"))),
        "dotdot": dict(ssd=_ssd(air="../outside/air")),
        "dotdot-source": dict(ssd=_ssd(air_source="../outside/p.fmu"),
                              members={"resources/t.fmu": truck, "../outside/p.fmu": air}),
        "absolute-source": dict(ssd=_ssd(air_source=str(outside / "p.fmu")),
                                members={"resources/t.fmu": truck, str(outside / "p.fmu"): air}),
        "control": dict(ssd=_ssd(air="air&#9;pipe")),
        "control-member": dict(ssd=_ssd(air_source="resources/p\x01.fmu"),
                               members={"resources/t.fmu": truck, "resources/p\x01.fmu": air}),
        "long": dict(ssd=_ssd(air="a" * 5000)),
        "symlink": dict(ssd=_ssd(air_source="resources/link.fmu"),
                        members={"resources/t.fmu": truck}, symlink="resources/link.fmu"),
        "duplicate-member": dict(duplicate="resources/p.fmu"),
        "duplicate-component": dict(ssd=_ssd(truck="same", air="same")),
        "folder-source": dict(ssd=_ssd(air_source="resources/"),
                              members={"resources/t.fmu": truck, "resources/": b""}),
        "not-a-zip": dict(members={"resources/t.fmu": truck, "resources/p.fmu": b"not a zip"}),
    }


HOSTILE = ["absolute", "absolute-pneumatics", "dotdot", "dotdot-source", "absolute-source",
           "control", "control-member", "long", "symlink", "duplicate-member",
           "duplicate-component", "folder-source", "not-a-zip"]


@pytest.mark.parametrize("case", HOSTILE)
def test_a_hostile_package_is_refused_in_one_line_and_writes_nothing_outside(
        fmus, sandbox, capsys, case):
    path = _package(fmus, sandbox / "hostile.ssp", **_hostile(fmus, sandbox)[case])
    before = files_under(sandbox)
    code = main(["run", str(path), "--stop-time", "0.01", "--quiet", "--out",
                 str(sandbox / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert files_under(sandbox / "outside") == []
    assert files_under(sandbox / "tmp") == []          # the extraction folder is gone
    assert files_under(sandbox) == before               # nothing else appeared either
    assert not (sandbox / "out").exists()


def test_component_names_never_become_paths(fmus, sandbox):
    """A name that is a reserved device name, or full of dots, runs: the FMUs are extracted as
    truck.fmu and pneumatics.fmu inside pneumaroll's own folder, whatever the names are."""
    from pneumaroll.orchestrator.ssp import package as package_module
    seen = []
    real = package_module.copy_member

    def spy(archive, member, target, what, limit):
        seen.append(Path(target))
        return real(archive, member, target, what, limit)
    package_module.copy_member = spy
    try:
        path = _package(fmus, sandbox / "odd.ssp", ssd=_ssd(truck="CON", air="..air.."))
        result = run_package(path, stop_time=0.01)
    finally:
        package_module.copy_member = real
    assert result.success and result.metadata["package"]["truck"] == "CON"
    assert [p.name for p in seen] == ["truck.fmu", "pneumatics.fmu"]
    assert all(p.parent.parent == sandbox / "tmp" and p.parent.name.startswith(
        f"pneumaroll-ssp-{os.getpid()}-") for p in seen)
    cleanup_extracted()  # the FMUs' own extraction folders live until the process ends
    assert files_under(sandbox / "tmp") == [] and files_under(sandbox / "outside") == []


def test_member_size_is_capped_on_the_bytes_inflated(tmp_path):
    """The cap holds for the declared size and for the bytes really inflated (a header that
    lies is caught while reading, not after a huge allocation)."""
    path = tmp_path / "big.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("big.xml", b"\0" * (2 << 20))
    with zipfile.ZipFile(path) as archive:
        with pytest.raises(SspError, match="unpacks to 2097152 bytes, more than the limit of 1048576"):
            read_member(archive, "big.xml", "big.zip", limit=1 << 20)
        archive.getinfo("big.xml").file_size = 1000  # a lying header
        with pytest.raises(SspError, match="big.xml"):
            read_member(archive, "big.xml", "big.zip", limit=1 << 20)


@pytest.mark.parametrize("name, expected", [
    ("cornering", "cornering"), ("my-run_2.b", "my-run_2.b"),
    ("../../etc", None), ("/abs/x", None), ("CON", None), ("nul.txt", None), ("", None),
    ("a" * 300, None), ("a\0b", None), (".hidden", None),
])
def test_folder_names_are_one_plain_component(name, expected):
    got = folder_name(name)
    if expected is not None:
        assert got == expected
    else:
        assert got != name and "/" not in got and "\0" not in got and len(got) <= 64
        assert got not in (".", "..") and not got.startswith(".")
        assert got.split(".")[0].upper() not in {"CON", "NUL"}
    assert folder_name(name) == got  # stable
    assert folder_name(name + "x") != got


def test_compare_of_a_scenario_named_as_a_path_stays_inside_out(fmus, sandbox):
    scenario = sandbox / "evil.toml"
    scenario.write_text('name = "../../outside/pwn"\nkind = "vehicle"\nstop_time = 0.05\n'
                        'layouts = ["oe"]\n')
    code = main(["compare", str(scenario), "--quiet", "--no-plots", "--fmu-dir",
                 str(Path(fmus["TruckMultibody"]).parent), "--out", str(sandbox / "cmp")])
    assert code in (0, 1)
    assert files_under(sandbox / "outside") == []
    assert any(p.endswith("summary.json") for p in files_under(sandbox / "cmp"))


# ------------------------------------------------------------------ --out and a user's folder
def _user_folder(folder):
    folder.mkdir(parents=True)
    (folder / "report.md").write_text("# my report\n")
    (folder / "thesis.tex").write_text("\\documentclass{article}\n")
    (folder / "data").mkdir()
    (folder / "data" / "measurements.csv").write_text("t,x\n0,1\n")
    return folder_state(folder)


def test_out_never_replaces_a_users_folder(fmus, tmp_path, capsys):
    mydocs = tmp_path / "mydocs"
    before = _user_folder(mydocs)
    code = main(["run", "static", "--layout", "oe", "--stop-time", "0.05", "--quiet",
                 "--fmu-dir", str(Path(fmus["TruckMultibody"]).parent), "--out", str(mydocs)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "not a pneumaroll result" in err[0], err
    assert "'data'" in err[0] or "'report.md'" in err[0]
    assert folder_state(mydocs) == before
    assert sorted(os.listdir(tmp_path)) == ["mydocs"]  # no staging or lock left beside it


def test_out_replaces_only_what_its_manifest_lists(tmp_path):
    out = tmp_path / "run"
    with OutputFolder(out) as folder:
        (folder.staging / "summary.json").write_text("{}")
        (folder.staging / "plots").mkdir()
        (folder.staging / "plots" / "roll.png").write_bytes(b"png")
        folder.commit()
    assert sorted(files_under(out)) == [MARKER, "plots", "plots/roll.png", "summary.json"]
    with OutputFolder(out) as folder:  # unchanged: replaced
        (folder.staging / "report.md").write_text("new")
        folder.commit()
    assert sorted(files_under(out)) == [MARKER, "report.md"]
    cases = {
        "added": lambda: (out / "thesis.tex").write_text("mine"),
        "edited": lambda: (out / "report.md").write_text("my notes on the run"),
        "folder": lambda: (out / "data").mkdir(),
        "link": lambda: (out / "link").symlink_to(tmp_path),
        "legacy marker": lambda: (out / MARKER).write_text("run written by pneumaroll\n"),
        "no marker": lambda: (out / MARKER).unlink(),
    }
    pristine = folder_state(out)
    for name, change in cases.items():
        change()
        state = folder_state(out)
        with pytest.raises(OutputError, match="not a pneumaroll result") as info:
            OutputFolder(out).acquire()
        assert "\n" not in str(info.value), name
        assert folder_state(out) == state, name
        for p in sorted(out.rglob("*"), reverse=True):  # back to the run as written
            if p.is_symlink() or p.is_file():
                p.unlink()
            else:
                p.rmdir()
        for rel, data in pristine.items():
            (out / rel).write_bytes(data)
    assert sorted(os.listdir(tmp_path)) == ["run"]


def test_files_added_during_a_run_are_kept(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    with OutputFolder(out) as folder:
        (folder.staging / "summary.json").write_text("{}")
        (out / "notes.txt").write_text("written while the run ran")
        with pytest.raises(OutputError, match="notes.txt"):
            folder.commit()
    assert os.listdir(out) == ["notes.txt"]


# ------------------------------------------------------------------ files a careless user wrote
SCENARIO_FILES = {
    "t_on = nan": ('stop_time = 2\n[inputs.a_y]\ntype = "trapezoid"\namplitude = 1\n'
                   't_on = nan\nt_off = 1\n', "inputs.a_y.t_on"),
    "amplitude = nan": ('[inputs.a_y]\ntype = "trapezoid"\namplitude = nan\nt_on = 0\nt_off = 1\n',
                        "inputs.a_y.amplitude"),
    "time = [0, nan]": ('[inputs.a_y]\ntype = "table"\ntime = [0, nan]\nvalue = [0, 1]\n',
                        "inputs.a_y.time"),
    "value = inf": ('[inputs.a_y]\ntype = "table"\ntime = [0, 1]\nvalue = [0, inf]\n',
                    "inputs.a_y.value"),
    "frequency = 1e300": ('[inputs.a_y]\ntype = "sine"\namplitude = 1\nfrequency = 1e300\n',
                          "inputs.a_y.frequency"),
    "settle_from = nan": ("stop_time = 2\nsettle_from = nan\n", "settle_from"),
    "settle_from = -5": ("stop_time = 2\nsettle_from = -5\n", "settle_from"),
    "settle_from = 1e300": ("stop_time = 2\nsettle_from = 1e300\n", "settle_from"),
    "inputs = 5": ("inputs = 5\n", "inputs"),
    "parameters = 5": ("parameters = 5\n", "parameters"),
    "bench = 'x'": ('bench = "x"\n', "bench"),
    "name = 5": ("name = 5\n", "name"),
    "a unit that explodes": ('stop_time = 2\n[parameters]\n"truck.m" = "1 kg**9**9**9"\n', "kg**9**9**9"),
    "a huge integer": ("stop_time = 99999999999999999999\n", "stop_time"),
    "deep nesting": ("x = " + "[" * 5000 + "]" * 5000 + "\n", "nests deeper"),
    "not UTF-8": (b'name = "\xff\xfe"\n', "not UTF-8"),
    "a table file that is a device": ('[inputs.a_y]\ntype = "table"\nfile = "/dev/zero"\n'
                                      'column = "a_y"\n', "not a regular file"),
    "a table of nan": ('[inputs.a_y]\ntype = "table"\nfile = "t.csv"\ncolumn = "a_y"\n',
                       "value [1]"),
    "a table that is not CSV": ('[inputs.a_y]\ntype = "table"\nfile = "bad.csv"\ncolumn = "a_y"\n',
                                "cannot read table"),
}


@pytest.mark.parametrize("case", list(SCENARIO_FILES))
def test_a_bad_scenario_file_is_one_line_naming_the_field(tmp_path, capsys, case):
    text, named = SCENARIO_FILES[case]
    path = tmp_path / "s.toml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    (tmp_path / "t.csv").write_text("time,a_y\n0,0\n1,nan\n")
    (tmp_path / "bad.csv").write_bytes(b"\x00\x01\xff garbage\n1,2,3\n")
    code = main(["run", str(path), "--layout", "oe", "--quiet", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert named in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "out").exists()


def test_an_oversized_scenario_file_is_refused_unread(tmp_path, capsys):
    path = tmp_path / "huge.toml"
    with open(path, "wb") as f:  # sparse: 10 GB on paper, nothing on disk
        f.truncate(10 << 30)
    code = main(["run", str(path), "--layout", "oe", "--quiet", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "more than the limit" in err[0], err


@pytest.mark.parametrize("option", ["truck.m=1 kg**9**9**9", "truck.m=1 kg**99", "truck.m=nan",
                                    "truck.m=1e999 kg", "truck.m=1 ((((kg))))"])
def test_a_set_value_that_would_explode_is_refused(capsys, tmp_path, option):
    code = main(["run", "static", "--layout", "oe", "--set", option, "--quiet", "--out",
                 str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "truck.m" in err[0], err


def test_a_parameter_out_of_range_names_parameter_and_unit(capsys, tmp_path):
    code = main(["run", "static", "--layout", "oe", "--set", "pneumatics.T0=-500 degC",
                 "--quiet", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "pneumatics.T0" in err and " K" in err


@pytest.mark.parametrize("body, named", [
    ('[parameters]\n"truck.m" = {start = 1e4, stop = 2e4, num = 1000}\n'
     '"truck.k_f" = {start = 1e5, stop = 2e5, num = 1000}\n'
     '"truck.c_f" = {start = 1e4, stop = 2e4, num = 1000}\n', "makes 2000000000 cases"),
    ('[random]\nn = 1000000000\nseed = 1\n[random.parameters]\n"truck.m" = {min = 1e4, max = 2e4}\n',
     "makes 2000000000 cases"),
    ('[parameters]\n"truck.m" = {start = 1e4, stop = 2e4, num = 1000000000}\n', "num"),
    ("random = 5\n", "random"),
    ("fixed = 5\n", "fixed"),
])
def test_a_sweep_of_too_many_cases_is_refused_before_building_them(tmp_path, body, named):
    from pneumaroll.orchestrator.sweep.spec import SweepError, load_spec
    path = tmp_path / "spec.toml"
    path.write_text('scenario = "static"\nstop_time = 0.1\n' + body)
    with pytest.raises(SweepError, match=named) as info:
        load_spec(path)
    assert "\n" not in str(info.value)


def test_the_sweep_case_cap_is_an_option(tmp_path, capsys):
    from pneumaroll.orchestrator.sweep.spec import load_spec
    path = tmp_path / "spec.toml"
    path.write_text('scenario = "static"\nstop_time = 0.1\nlayouts = ["oe"]\n[parameters]\n'
                    '"truck.m" = {start = 1e4, stop = 2e4, num = 30}\n')
    assert len(load_spec(path, max_cases=30).cases) == 30
    code = main(["sweep", str(path), "--max-cases", "29", "--out", str(tmp_path / "sw")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--max-cases" in err[0]
    assert not (tmp_path / "sw").exists()


def test_an_unknown_scheduler_is_one_line(tmp_path, capsys):
    path = tmp_path / "spec.toml"
    path.write_text('scenario = "static"\nstop_time = 0.1\n')
    code = main(["sweep", str(path), "--scheduler", "junk://x", "--out", str(tmp_path / "sw")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--scheduler" in err[0]


@pytest.mark.parametrize("stop, step, named", [
    ("NaN", "0.001", "stopTime"), ("-1", "0.001", "stopTime"), ("INF", "0.001", "stopTime"),
    ("1.0", "fast", "baseStepSize"), ("1.0", "0", "baseStepSize"),
])
def test_package_experiment_numbers_are_checked(fmus, sandbox, capsys, stop, step, named):
    path = _package(fmus, sandbox / "p.ssp", ssd=_ssd(stop=stop, step=step))
    code = main(["run", str(path), "--quiet", "--out", str(sandbox / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and named in err[0] and "--step" not in err[0], err


# ------------------------------------------------------------------ temporary folders, tables
def test_a_full_temporary_folder_is_named_as_such(fmus, monkeypatch, tmp_path):
    import errno

    from pneumaroll.orchestrator.engine import fmu as fmu_module

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(fmu_module, "extract", full)
    copy = tmp_path / "truck.fmu"
    copy.write_bytes(Path(fmus["TruckMultibody"]).read_bytes() + b"")  # a checksum not seen yet
    with zipfile.ZipFile(copy, "a") as archive:
        archive.writestr("documentation/extra.txt", "makes the checksum new")
    with pytest.raises(fmu_module.FMUError) as info:
        fmu_module.extract_once(copy)
    message = str(info.value)
    assert "temporary folder" in message and "No space left on device" in message
    assert "not a readable FMU" not in message


def test_a_killed_package_run_leaves_a_folder_the_next_run_removes(fmus, tmp_path):
    import signal
    import subprocess
    import sys
    import time
    tmp = tmp_path / "tmpdir"
    tmp.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PNEUMAROLL_FMU_DIR"}
    env["TMPDIR"] = str(tmp)
    path = _package(fmus, tmp_path / "long.ssp", ssd=_ssd(stop="600"))
    cli = [sys.executable, "-m", "pneumaroll.orchestrator.cli"]
    proc = subprocess.Popen([*cli, "run", str(path), "--quiet", "--out", str(tmp_path / "a")],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not list(tmp.glob("pneumaroll-ssp-*")) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    left = list(tmp.glob("pneumaroll-ssp-*"))
    assert left and all(f"-{proc.pid}-" in p.name for p in left)  # the one documented pattern
    done = subprocess.run([*cli, "run", "static", "--layout", "oe", "--stop-time", "0.05",
                           "--quiet", "--no-plots", "--fmu-dir",
                           str(Path(fmus["TruckMultibody"]).parent), "--out", str(tmp_path / "b")],
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert not any(p.exists() for p in left)


def test_a_table_signal_is_evaluated_from_arrays_built_once():
    from pneumaroll.signals import Table
    t = np.linspace(0.0, 10.0, 100_001)
    table = Table(tuple(t), tuple(np.sin(t)))
    probe = np.linspace(-1.0, 11.0, 37)
    expected = np.interp(probe, t, np.sin(t))

    class Untouchable(tuple):
        def __iter__(self):
            raise AssertionError("the tuple was converted again")
        __len__ = __iter__
    object.__setattr__(table, "time", Untouchable())
    object.__setattr__(table, "value", Untouchable())
    assert [table(x) for x in probe] == list(expected)


@pytest.mark.parametrize("identifier", ["../../../tmp/evil", "/abs/lib", "a b", ""])
def test_a_model_identifier_that_is_a_path_is_refused(fmus, tmp_path, capsys, identifier):
    """The identifier names the binary fmpy loads: ``../../x`` would load a library from outside
    the FMU.  It must be a C identifier, as FMI 2.0 says."""
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(fmus["PneumaticSuspensionOE"]) as src, zipfile.ZipFile(bad, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = re.sub(rb'modelIdentifier="[^"]*"',
                              f'modelIdentifier="{identifier}"'.encode(), data)
            dst.writestr(info, data)
    code = main(["run", "static", "--layout", "oe", "--pneumatics-fmu", str(bad), "--quiet",
                 "--fmu-dir", str(Path(fmus["TruckMultibody"]).parent), "--out",
                 str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "is not a C identifier" in err[0], err


def test_a_scenario_component_that_is_not_a_zip_is_one_line(fmus, sandbox, capsys):
    scenario = '''
  <ssd:Component name="road" type="application/x-fmu-sharedlibrary" source="resources/s.fmu">
   <ssd:Connectors><ssd:Connector name="a_y" kind="output"><ssc:Real/></ssd:Connector>
   </ssd:Connectors></ssd:Component>'''
    ssd = _ssd(extra=scenario).replace(
        "</ssd:Connections>", '<ssd:Connection startElement="road" startConnector="a_y" '
        'endElement="chassis" endConnector="a_y"/></ssd:Connections>')
    ssd = ssd.replace('<ssd:Connector name="F_fl" kind="input">',
                      '<ssd:Connector name="a_y" kind="input"><ssc:Real/></ssd:Connector>'
                      '<ssd:Connector name="F_fl" kind="input">', 1)
    path = _package(fmus, sandbox / "s.ssp", ssd=ssd,
                    members={"resources/t.fmu": "TruckMultibody",
                             "resources/p.fmu": "PneumaticSuspensionOE",
                             "resources/s.fmu": b"not a zip at all"})
    code = main(["run", str(path), "--quiet", "--out", str(sandbox / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "not an FMU (not a zip archive)" in err[0], err


def test_a_name_too_long_for_the_file_system_is_refused_as_a_name():
    """A scenario or layout name longer than a file name may be (found by the fuzz test of
    sweep specs) is an unknown name in one line, not an OSError (ENAMETOOLONG)."""
    from pneumaroll.orchestrator.inputs.layout_files import is_layout_file
    from pneumaroll.orchestrator.inputs.scenarios import ScenarioError, load
    long_name = "a" * 5000
    with pytest.raises(ScenarioError, match="unknown scenario") as caught:
        load(long_name)
    assert "\n" not in str(caught.value)
    assert not is_layout_file(long_name)
