"""The one rule of every ``--out`` (docs/cli.md, "Output folders and files"), the files written
beside a user's folder (never through a link), names that would share a folder, and special
files given as inputs (docs/reliability.md).  Every refusal is one line, exit 2, and leaves the
user's files as they were."""
from __future__ import annotations

import argparse
import json
import os
import threading
from pathlib import Path

import pytest

from pneumaroll.fmus.builder.atomic import UnsafeFileError, atomic_path, open_own
from pneumaroll.orchestrator.cli import build_parser, main
from pneumaroll.orchestrator.records import outdir
from pneumaroll.orchestrator.records.outdir import (MARKER, OutputError, OutputFolder, StoreFolder,
                                                    file_stamp, written_by_pneumaroll)

REPO = Path(__file__).resolve().parents[1]
SWEEP_SPEC = ('scenario = "static"\nlayouts = ["oe"]\nstop_time = 1.0\n[parameters]\n'
              '"pneumatics.dead_band" = [0.004]\n')


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return str(Path(fmus["TruckMultibody"]).parent)


def state(path):
    """Every entry under ``path`` (or the file itself) with its bytes."""
    path = Path(path)
    if path.is_file():
        return path.read_bytes()
    return {str(p.relative_to(path)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(path.rglob("*"))}


def refused(capsys, argv):
    """The one line of a refused command."""
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "Traceback" not in err[0], (code, err)
    return err[0]


# --------------------------------------------------------------- every --out, one rule
def _out_commands():
    """``{sub-command: --out action}`` of the CLI's parser: every command that takes --out."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = {}
    for name, command in sub.choices.items():
        for action in command._actions:
            if "--out" in action.option_strings:
                out[name] = action
    return out


# How each command that takes --out is run against a user's folder (or file) of that name: a
# new command with --out fails the test below until it is listed here, and then until it
# refuses that folder (the rule of records/outdir.py).
OUT_COMMANDS = {
    "run": ("folder", ["run", "static", "--layout", "oe", "--stop-time", "0.05", "--quiet"]),
    "compare": ("folder", ["compare", "static", "--quiet"]),
    "sweep": ("folder", ["sweep", "{sweep_spec}", "--quiet", "--no-plots"]),
    "optimize": ("folder", ["optimize", str(REPO / "examples" / "optimize_balanced.toml"),
                            "--quiet", "--no-plots"]),
    "sensitivity": ("folder", ["sensitivity", str(REPO / "examples" / "sensitivity_assumed.toml"),
                               "--quiet", "--no-plots"]),
    "frequency-response": ("folder", ["frequency-response", "--layout", "oe", "--quiet"]),
    "convergence": ("folder", ["convergence", "static", "--layout", "oe", "--quiet"]),
    "build-fmus": ("folder", ["build-fmus", "--quiet"]),
    "export-ssp": ("file", ["export-ssp", "bump", "--layout", "oe"]),
    "layout": ("file", ["layout", "oe"]),
    "road": ("file", ["road", "--class", "C", "--length", "100 m"]),
}
NO_FMU_DIR = {"layout", "build-fmus", "road"}


def test_every_out_option_is_listed():
    assert sorted(_out_commands()) == sorted(OUT_COMMANDS)


@pytest.mark.parametrize("command", sorted(OUT_COMMANDS))
def test_every_out_refuses_what_the_project_did_not_write(command, fmu_dir, tmp_path, capsys):
    """The user's folder (a report, notes and data) or file named as --out: refused in one
    line before anything is computed or written, and left exactly as it was."""
    what, argv = OUT_COMMANDS[command]
    spec = tmp_path / "spec.toml"
    spec.write_text(SWEEP_SPEC)
    argv = [a.replace("{sweep_spec}", str(spec)) for a in argv]
    if what == "folder":
        target = tmp_path / "mine"
        target.mkdir()
        (target / "report.md").write_text("my notes\n")
        (target / "TruckMultibody.fmu").write_bytes(b"my own FMU, not pneumaroll's")
    else:
        suffix = ".ssp" if command == "export-ssp" else ".svg"
        target = tmp_path / f"thesis{suffix}"
        target.write_bytes(b"my thesis figure")
    before = state(target)
    extra = [] if command in NO_FMU_DIR else ["--fmu-dir", fmu_dir]
    line = refused(capsys, argv + extra + ["--out", str(target)])
    assert str(target) in line and ("not a pneumaroll result" in line or "pneumaroll wrote" in line)
    assert state(target) == before
    assert sorted(os.listdir(tmp_path)) == sorted(["spec.toml", target.name])  # no lock left


# --------------------------------------------------------------------- links and locks
def test_a_symlinked_lock_is_refused_and_its_target_untouched(fmu_dir, tmp_path, capsys,
                                                              monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("thesis.txt").write_text("four years of work\n")
    os.symlink("thesis.txt", ".lk.pneumaroll-lock")
    line = refused(capsys, ["run", "bump", "--layout", "oe", "--fmu-dir", fmu_dir,
                            "--quiet", "--out", "lk"])
    assert ".lk.pneumaroll-lock" in line and "symbolic link" in line
    assert Path("thesis.txt").read_text() == "four years of work\n"
    assert sorted(os.listdir()) == [".lk.pneumaroll-lock", "thesis.txt"]


@pytest.mark.parametrize("plant", ["hard link", "a user's file"])
def test_a_lock_that_is_not_pneumarolls_is_refused_untouched(tmp_path, plant):
    thesis = tmp_path / "thesis.txt"
    thesis.write_text("four years of work\n")
    lock = tmp_path / ".lk.pneumaroll-lock"
    if plant == "hard link":
        os.link(thesis, lock)
    else:
        lock.write_text("my notes on the lock\n")
    before = lock.read_bytes()
    with pytest.raises(OutputError, match="lock file") as info:
        OutputFolder(tmp_path / "lk").acquire()
    assert "\n" not in str(info.value)
    assert lock.read_bytes() == before and thesis.read_text() == "four years of work\n"
    assert not (tmp_path / "lk").exists()


def test_a_stale_lock_of_a_killed_run_is_taken_over(tmp_path):
    (tmp_path / ".lk.pneumaroll-lock").write_text("4194303\n")  # a pid, as a killed run left it
    with OutputFolder(tmp_path / "lk") as folder:
        folder.commit()
    assert sorted(os.listdir(tmp_path)) == ["lk"]


def test_a_temporary_file_swapped_for_a_link_is_not_renamed_into_place(tmp_path):
    thesis = tmp_path / "thesis.txt"
    thesis.write_text("mine\n")
    with pytest.raises(UnsafeFileError, match="replaced while it was written"):
        with atomic_path(tmp_path / "summary.json") as tmp:
            tmp.unlink()
            tmp.symlink_to(thesis)
    assert thesis.read_text() == "mine\n" and not (tmp_path / "summary.json").exists()


def test_open_own_never_follows_a_link(tmp_path):
    (tmp_path / "thesis.txt").write_text("mine\n")
    os.symlink("thesis.txt", tmp_path / "marker")
    with pytest.raises(UnsafeFileError, match="symbolic link"):
        open_own(tmp_path / "marker")
    assert (tmp_path / "thesis.txt").read_text() == "mine\n"


# ----------------------------------------------------------- kinds, resuming, the swap race
def test_a_folder_of_one_kind_is_never_reused_for_another(fmu_dir, tmp_path, capsys):
    out = tmp_path / "cmp"
    with OutputFolder(out, "compare") as folder:
        (folder.staging / "report.md").write_text("# comparison\n")
        folder.commit()
    before = state(out)
    line = refused(capsys, ["run", "static", "--layout", "oe", "--fmu-dir", fmu_dir, "--quiet",
                            "--out", str(out)])
    assert "'compare'" in line and "'run'" in line and str(out) in line
    with StoreFolder(tmp_path / "sens", "sensitivity"):
        pass
    line = refused(capsys, ["optimize", str(REPO / "examples" / "optimize_balanced.toml"),
                            "--fmu-dir", fmu_dir, "--quiet", "--out", str(tmp_path / "sens")])
    assert "'sensitivity'" in line and "'optimize'" in line
    assert state(out) == before


def test_a_store_folder_resumes_only_its_own_files(tmp_path):
    from pneumaroll.orchestrator.records import storage
    out = tmp_path / "sweep"
    with StoreFolder(out, "sweep"):
        storage.write_json(out / "cases" / "a" / "summary.json", {"status": "finished"})
    with StoreFolder(out, "sweep"):  # resumed: what it wrote is its own
        storage.write_json(out / "cases" / "b" / "summary.json", {"status": "finished"})
    listed = json.loads((out / MARKER).read_text())["entries"]
    assert sorted(listed) == ["cases", "cases/a", "cases/a/summary.json", "cases/b",
                              "cases/b/summary.json"]
    (out / "cases" / "a" / "summary.json").write_text("edited by hand")
    with pytest.raises(OutputError, match="cases/a/summary.json', was changed"):
        StoreFolder(out, "sweep").acquire()
    assert (out / "cases" / "a" / "summary.json").read_text() == "edited by hand"


def test_a_killed_store_invocation_is_resumed_from_its_journal(tmp_path):
    """What a killed invocation wrote is in the journal, not yet in the marker: the next
    invocation folds it in (and removes the temporary file the kill left) instead of refusing
    its own files; a file nobody recorded is still refused."""
    from pneumaroll.orchestrator.records import storage
    out = tmp_path / "study"
    folder = StoreFolder(out, "optimize").acquire()
    storage.write_json(out / "cases" / "a" / "summary.json", {"status": "finished"})
    folder._record_intent(out / "cases" / "a" / "result.csv")  # its atomic write, cut short:
    (out / "cases" / "a" / ".result.csv.x1y2.tmp").write_text("half")
    folder._watch.__exit__(None, None, None)  # killed: no release, the lock goes with the process
    os.close(folder._journal)
    folder.lock.release()
    (out / "journal-free.txt").write_text("mine")
    with pytest.raises(OutputError, match="journal-free.txt"):
        StoreFolder(out, "optimize").acquire()
    (out / "journal-free.txt").unlink()
    with StoreFolder(out, "optimize"):
        pass
    assert sorted(p.name for p in (out / "cases" / "a").iterdir()) == ["summary.json"]
    assert "cases/a/summary.json" in json.loads((out / MARKER).read_text())["entries"]


def test_a_file_added_while_a_store_is_written_is_kept_and_refused_next(tmp_path, caplog):
    out = tmp_path / "sweep"
    with StoreFolder(out, "sweep") as folder:
        (out / "notes.txt").write_text("written while the sweep ran")
    assert folder.foreign is not None and "notes.txt" in folder.foreign
    assert "notes.txt" in caplog.text
    assert (out / "notes.txt").read_text() == "written while the sweep ran"
    with pytest.raises(OutputError, match="notes.txt"):
        StoreFolder(out, "sweep").acquire()


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2", "two renames"])
def test_a_file_written_right_after_the_last_check_is_not_deleted(tmp_path, monkeypatch, exchange):
    """The previous run is renamed away first and checked again: a file written into it
    between the commit's check and the swap puts it back in place, with the file, and the
    commit fails in one line (before: deleted with the previous run, and success reported)."""
    out = tmp_path / "run"
    with OutputFolder(out) as folder:
        (folder.staging / "summary.json").write_text("{}")
        folder.commit()
    real = outdir._exchange

    def late_writer(a, b):
        (out / "notes.txt").write_text("written after the check")
        return real(a, b) if exchange else False
    monkeypatch.setattr(outdir, "_exchange", late_writer)
    with OutputFolder(out) as folder:
        (folder.staging / "summary.json").write_text('{"new": 1}')
        with pytest.raises(OutputError, match="notes.txt.*added during the swap") as info:
            folder.commit()
    assert "\n" not in str(info.value)
    assert (out / "notes.txt").read_text() == "written after the check"
    assert (out / "summary.json").read_text() == "{}"
    assert sorted(os.listdir(tmp_path)) == ["run"]


def test_the_previous_run_is_removed_entry_by_entry(tmp_path):
    out = tmp_path / "run"
    with OutputFolder(out) as folder:
        (folder.staging / "a.txt").write_text("a")
        folder.commit()
    (out / "b.txt").write_text("appeared in the last instant")
    assert outdir.remove_listed(out) == ["b.txt"]
    assert sorted(os.listdir(out)) == [MARKER, "b.txt"]


# ------------------------------------------------------------------------- --out files
def test_a_drawing_replaces_its_own_file_only(tmp_path, capsys):
    drawing = tmp_path / "oe.svg"
    assert main(["layout", "oe", "--out", str(drawing)]) == 0
    assert written_by_pneumaroll(drawing)
    assert main(["layout", "balanced", "--out", str(drawing)]) == 0  # its own: replaced
    capsys.readouterr()
    png = tmp_path / "oe.png"
    png.write_bytes(b"\x89PNG my own figure")
    line = refused(capsys, ["layout", "oe", "--out", str(png)])
    assert "not a file pneumaroll wrote" in line and png.read_bytes() == b"\x89PNG my own figure"


@pytest.mark.parametrize("suffix", [".png", ".pdf"])
def test_every_drawing_format_carries_the_stamp(tmp_path, suffix):
    path = tmp_path / f"oe{suffix}"
    assert main(["layout", "oe", "--out", str(path)]) == 0
    assert written_by_pneumaroll(path)


def test_export_ssp_replaces_its_own_package_only(fmu_dir, tmp_path, capsys):
    package = tmp_path / "bump.ssp"
    for _ in range(2):  # the second replaces the first: it carries the stamp
        assert main(["export-ssp", "bump", "--layout", "oe", "--fmu-dir", fmu_dir,
                     "--out", str(package)]) == 0
    import zipfile
    assert zipfile.ZipFile(package).comment == file_stamp("ssp").encode()
    assert sorted(os.listdir(tmp_path)) == ["bump.ssp"]


# ----------------------------------------------------------- names that share a folder
LAYOUT = (REPO / "examples" / "layouts" / "cross_member.toml").read_text()


def _layout_file(folder, name, file_name=None):
    path = Path(folder) / f"{file_name or name.strip('.-_') or 'x'}-{abs(hash(name))}.toml"
    path.write_text(LAYOUT.replace('name = "cross_member"', f"name = {json.dumps(name)}", 1))
    return str(path)


@pytest.mark.parametrize("names", [["oe."], ["oe_"], ["balanced-"], ["a.b", "a_b"], ["Cross", "cross"]])
def test_layouts_that_would_share_a_folder_are_refused_before_anything(names, fmu_dir, tmp_path,
                                                                      capsys):
    files = [_layout_file(tmp_path, n) for n in names]
    out = tmp_path / "cmp"
    line = refused(capsys, ["compare", "bump", "--layouts", ",".join(["oe", "balanced", *files]),
                            "--fmu-dir", fmu_dir, "--quiet", "--out", str(out)])
    assert "would be written into the same folder" in line and repr(names[-1]) in line
    assert not out.exists()


@pytest.mark.parametrize("where", ["layout", "valve"])
def test_a_name_with_a_final_newline_is_refused(where, tmp_path, capsys):
    from pneumaroll.layout import Layout, LayoutError
    from pneumaroll.orchestrator.inputs.layout_files import read_layout
    text = LAYOUT.replace('name = "cross"', 'name = "cross\\n"') if where == "valve" else \
        LAYOUT.replace('name = "cross_member"', 'name = "cross_member\\n"')
    path = tmp_path / "newline.toml"
    path.write_text(text)
    line = refused(capsys, ["layout", str(path)])
    assert "\\n'" in line and "name" in line
    good = read_layout(REPO / "examples" / "layouts" / "cross_member.toml")
    doc = good.to_dict()
    if where == "valve":
        doc["valves"][0]["name"] = "cross\n"
    else:
        doc["name"] = "cross_member\n"
    with pytest.raises(LayoutError, match="must start with a letter"):
        Layout.from_dict(doc)


def test_a_folder_name_never_keeps_a_final_newline():
    from pneumaroll.orchestrator.records.safe_names import folder_name
    assert "\n" not in folder_name("bump\n") and folder_name("bump\n") != "bump"


# -------------------------------------------------------------------- special files
def _unblock_later(fifo, seconds=10.0):
    """Should the command open the FIFO (the hole), open it for writing after ``seconds`` so
    that the test fails on its assertion instead of hanging."""
    def writer():
        try:
            fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
            os.close(fd)
        except OSError:
            pass
    timer = threading.Timer(seconds, writer)
    timer.daemon = True
    timer.start()
    return timer


SPECIAL = {
    "layout file": (["layout", "{fifo}.toml"], "layout file"),
    "scenario file": (["run", "{fifo}.toml", "--layout", "oe", "--quiet"], "scenario"),
    "layout of a run": (["run", "static", "--layout", "{fifo}.toml", "--quiet"], "layout file"),
    "table file": (["run", "{scenario}", "--layout", "oe", "--quiet"], "table"),
    "sweep spec": (["sweep", "{fifo}.toml", "--quiet"], "sweep spec"),
    "study spec": (["optimize", "{fifo}.toml", "--quiet"], "study spec"),
    "SSP package": (["run", "{fifo}.ssp", "--quiet"], "SSP package"),
    "FMU file": (["run", "static", "--layout", "oe", "--truck-fmu", "{fifo}.fmu", "--quiet"],
                 "FMU file"),
}


@pytest.mark.parametrize("case", list(SPECIAL))
def test_a_fifo_given_as_an_input_is_refused_unopened(case, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv, what = SPECIAL[case]
    fifo = tmp_path / ("table.csv" if case == "table file" else "input.ssp" if case == "SSP package"
                       else "truck.fmu" if case == "FMU file" else "input.toml")
    os.mkfifo(fifo)
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(f'[inputs.a_y]\ntype = "table"\nfile = "{fifo.name}"\ncolumn = "a_y"\n')
    timer = _unblock_later(fifo)
    argv = [a.replace("{fifo}.toml", str(fifo)).replace("{fifo}.ssp", str(fifo))
            .replace("{fifo}.fmu", str(fifo)).replace("{scenario}", str(scenario)) for a in argv]
    line = refused(capsys, argv + ["--out", str(tmp_path / "out")] if argv[0] != "layout" else argv)
    timer.cancel()
    assert "FIFO" in line and what in line, line
    assert not (tmp_path / "out").exists()


def test_a_file_that_appears_while_the_previous_run_is_removed_is_kept(tmp_path, monkeypatch,
                                                                      caplog):
    out = tmp_path / "run"
    with OutputFolder(out) as folder:
        (folder.staging / "a.txt").write_text("a")
        folder.commit()
    real = outdir.remove_listed

    def racing(previous):
        (Path(previous) / "late.txt").write_text("written in the last instant")
        return real(previous)
    monkeypatch.setattr(outdir, "remove_listed", racing)
    with OutputFolder(out) as folder:
        (folder.staging / "b.txt").write_text("b")
        folder.commit()
    assert sorted(os.listdir(out)) == [MARKER, "b.txt"]
    assert (folder.kept / "late.txt").read_text() == "written in the last instant"
    assert folder.kept.parent.name.startswith("run.pneumaroll-kept-") and "late.txt" in caplog.text
