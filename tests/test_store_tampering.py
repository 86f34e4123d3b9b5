"""A sweep's or study's store (``manifest.json``, ``cases/<id>/summary.json``) changed since
pneumaroll wrote it: truncated, of the wrong JSON types, of another format version, with bad
numbers; each is refused in one line naming the file, never a traceback, and the file is left
as it is; a missing case file is a case not run yet (docs/reliability.md)."""
from __future__ import annotations

import json

import pytest

from pneumaroll.orchestrator.sweep import store

CASE = "c0ffee"


def _summary(**changes):
    doc = {"status": "finished", "message": "", "case": {"id": CASE, "layout": "oe"},
           "fmus": {"truck": {"sha256": "ab"}}, "warnings": [], "peak_roll_deg": 1.5}
    doc.update(changes)
    return doc


def _write_case(folder, text):
    path = folder / "cases" / CASE / "summary.json"
    path.parent.mkdir(parents=True)
    path.write_text(text)
    return path


TAMPERED_CASES = {
    "truncated": (json.dumps(_summary())[:40], "is not a complete JSON document"),
    "a list": ("[1, 2]", "holds a list, not a case summary"),
    "status a number": (json.dumps(_summary(status=3)), "status 3 is not one of"),
    "another case": (json.dumps(_summary(case={"id": "other"})), "does not describe case 'c0ffee'"),
    "fmus a list": (json.dumps(_summary(fmus=["x"])), "fmus is not a table"),
    "warnings a string": (json.dumps(_summary(warnings="x")), "warnings is not a list"),
    "a key figure text": (json.dumps(_summary(peak_roll_deg="1.5")), "key figure peak_roll_deg"),
    "not UTF-8": ('{"status": "\xff"}', None),
}


@pytest.mark.parametrize("case", list(TAMPERED_CASES))
def test_a_tampered_case_summary_is_refused_in_one_line(tmp_path, case):
    text, words = TAMPERED_CASES[case]
    path = _write_case(tmp_path, text)
    if case == "not UTF-8":
        path.write_bytes(b'{"status": "\xff"}')
        words = "is not UTF-8 text"
    before = path.read_bytes()
    with pytest.raises(store.StoreError) as caught:
        store.read_case(tmp_path, CASE)
    message = str(caught.value)
    assert words in message and str(path) in message and "\n" not in message
    assert path.read_bytes() == before


def test_a_missing_case_is_not_run_yet_and_an_honest_one_reads(tmp_path):
    assert store.read_case(tmp_path, CASE) is None
    _write_case(tmp_path, json.dumps(_summary(peak_roll_deg=None)))
    assert store.read_case(tmp_path, CASE)["status"] == "finished"


TAMPERED_MANIFESTS = {
    "truncated": ('{"invocations": [', "is not a complete JSON document"),
    "a string": ('"manifest"', "holds a str, not a store manifest"),
    "another format": (json.dumps({"store_format": 99, "invocations": []}), "store format 99"),
    "invocations a table": (json.dumps({"invocations": {"0": 1}}), "invocations is not a list"),
    "invocations of numbers": (json.dumps({"invocations": [1]}), "invocations is not a list"),
    "versions a list": (json.dumps({"invocations": [], "versions": []}), "versions is not a table"),
    "fmus a number": (json.dumps({"invocations": [], "fmus": 5}), "fmus is not a table"),
}


@pytest.mark.parametrize("case", list(TAMPERED_MANIFESTS))
def test_a_tampered_manifest_is_refused_in_one_line(tmp_path, case):
    text, words = TAMPERED_MANIFESTS[case]
    path = tmp_path / "manifest.json"
    path.write_text(text)
    with pytest.raises(store.StoreError) as caught:
        store.read_manifest(tmp_path)
    assert words in str(caught.value) and "\n" not in str(caught.value)
    assert path.read_text() == text


def test_the_manifest_records_its_format(tmp_path):
    store.write_manifest(tmp_path, {"invocations": []})
    assert store.read_manifest(tmp_path)["store_format"] == store.STORE_FORMAT
    assert store.read_manifest(tmp_path / "new") is None


@pytest.mark.parametrize("command", ["sweep", "optimize"])
def test_a_command_resuming_a_tampered_store_is_one_line_exit_2(tmp_path, capsys, fmus, command):
    """``sweep`` and ``optimize`` on a folder whose store was tampered with: exit 2, one line,
    the folder's files unchanged, nothing run."""
    from pathlib import Path

    from pneumaroll.orchestrator.cli import main
    out = tmp_path / "out"
    out.mkdir()
    (out / "manifest.json").write_text('{"invocations": {"0": 1}}')
    spec = tmp_path / "spec.toml"
    if command == "sweep":
        spec.write_text('scenario = "bump"\nlayouts = ["oe"]\nstop_time = 0.5\n'
                        '[parameters]\n"truck.r_phi" = [1.0]\n')
    else:
        spec.write_text('scenarios = ["bump"]\nlayouts = ["oe"]\nstop_time = 0.5\nseed = 1\n'
                        '[parameters]\n"truck.r_phi" = {min = 0.8, max = 1.2}\n'
                        '"pneumatics.dead_band" = {min = "4 mm", max = "10 mm"}\n'
                        '[[objectives]]\nfigure = "peak_roll_deg"\n'
                        '[[objectives]]\nfigure = "air_used_kg"\n'
                        '[optimize]\npopulation = 4\ngenerations = 1\n')
    fmu_dir = str(Path(next(iter(fmus.values()))).parent)
    assert main([command, str(spec), "--out", str(out), "--quiet", "--no-plots",
                 "--fmu-dir", fmu_dir]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert (out / "manifest.json").read_text() == '{"invocations": {"0": 1}}'
    assert not (out / "cases").exists()
