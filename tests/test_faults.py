"""Runs that fail, are interrupted or collide leave an honest record (docs/reliability.md).

Each fault is real where the test can make it: SIGKILL and SIGINT of a subprocess, a Python
FMU that hangs in ``fmi2DoStep``, a read-only and a full file system (tmpfs, as root; skipped
otherwise), ``chmod`` (as non-root), a second process holding the lock.  A full disk is also
simulated by an ``OSError`` injected into the writer, so that it is tested everywhere.
"""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from processes import scaled, wait_cpu, wait_for, wait_idle

CLI = [sys.executable, "-m", "pneumaroll.orchestrator.cli"]


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return str(next(iter(fmus.values())).parent)


def env_with(tmp_path, **extra):
    """The environment of a CLI subprocess with its own temporary directory (so that what it
    leaves there can be counted) and no FMU-folder default."""
    tmp = tmp_path / "tmpdir"
    tmp.mkdir(exist_ok=True)
    env = {k: v for k, v in os.environ.items() if k != "PNEUMAROLL_FMU_DIR"}
    env.update(TMPDIR=str(tmp), **extra)
    return env


def cli(*args, env=None, timeout=600, cwd=None):
    return subprocess.run([*CLI, *args], capture_output=True, text=True, env=env, timeout=timeout,
                          cwd=cwd)


def one_line(proc):
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    return lines[0]


def folder_state(folder):
    """{relative name: bytes} of every file in a folder."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(Path(folder).rglob("*"))
            if p.is_file()}


def leftovers(parent, name):
    return sorted(p.name for p in Path(parent).iterdir() if p.name.startswith(f".{name}.pneumaroll-"))


def own_temp_folders(tmp_path):
    return sorted(p.name for p in (tmp_path / "tmpdir").iterdir() if p.name.startswith("pneumaroll-"))


@pytest.fixture(scope="module")
def earlier_run(tmp_path_factory, fmu_dir):
    """A finished balanced static run (1 s), the 'previous run' the faults must not damage."""
    out = tmp_path_factory.mktemp("earlier") / "run"
    proc = cli("run", "static", "--layout", "balanced", "--stop-time", "1", "--fmu-dir", fmu_dir,
               "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    return folder_state(out)


def restore(folder, state):
    folder = Path(folder)
    for name, data in state.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(data)


# A CLI run in a subprocess with one of pneumaroll's writers patched: a test hook without any
# hook in the product.  PATCH is the body of the replacement ``write_json`` / ``write_csv``.
PATCHED = """
import sys
from pneumaroll.orchestrator.records import storage
from pneumaroll.orchestrator.report import output
from pneumaroll.orchestrator.cli import main
kind = sys.argv[1]
original_json, original_csv = storage.write_json, storage.write_csv
def write_json(path, data):
    if kind == "pause-before-summary" and path.name == "summary.json":
        print("writing summary", flush=True)
        import time
        time.sleep(600)
    original_json(path, data)
def write_csv(path, result):
    if kind == "disk-full":
        import errno, os
        open(str(path) + ".piece", "w").write("half a result")  # as a real full disk would
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
    original_csv(path, result)
original_text = storage.write_text
def write_text(path, text):
    if kind == "disk-full-text" and path.name == "result.csv":
        import errno, os
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
    original_text(path, text)
storage.write_json, storage.write_csv, storage.write_text = write_json, write_csv, write_text
sys.exit(main(sys.argv[2:]))
"""


SPEC = 'scenario = "static"\nlayouts = ["oe"]\nstop_time = 1.0\n[parameters]\n"pneumatics.dead_band" = [0.004]\n'


def patched(kind, *args, env=None):
    return subprocess.Popen([sys.executable, "-c", PATCHED, kind, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


# ----------------------------------------------------------------------- atomic folders
def test_sigkill_while_writing_keeps_the_previous_run_whole(tmp_path, fmu_dir, earlier_run):
    """Killed between writing result.csv and summary.json: the folder holds the earlier run,
    byte for byte, and the next run cleans what the killed one staged."""
    out = tmp_path / "run"
    restore(out, earlier_run)
    proc = patched("pause-before-summary", "run", "cornering", "--layout", "oe", "--stop-time", "2",
                   "--fmu-dir", fmu_dir, "--out", str(out), "--quiet", env=env_with(tmp_path))
    assert proc.stdout.readline().strip() == "writing summary"
    staged = [tmp_path / n for n in leftovers(tmp_path, "run") if "staging" in n]
    assert staged and (staged[0] / "result.csv").is_file()  # the new result was written ...
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert folder_state(out) == earlier_run  # ... but not where a reader would take it
    assert json.loads((out / "summary.json").read_text())["settings"]["layout"] == "balanced"

    again = cli("run", "cornering", "--layout", "oe", "--stop-time", "2", "--fmu-dir", fmu_dir,
                "--out", str(out), "--quiet", env=env_with(tmp_path))
    assert again.returncode == 0, again.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"]["layout"] == "oe" and summary["settings"]["stop_time"] == 2.0
    assert read_csv(str(out / "result.csv"))["time"][-1] == pytest.approx(2.0)
    assert leftovers(tmp_path, "run") == []  # the killed run's staging folder is gone
    assert own_temp_folders(tmp_path) == []  # and the extraction folders of both runs


def test_a_failed_run_leaves_only_its_own_files(tmp_path, fmu_dir, third_party_fmu, earlier_run):
    out = tmp_path / "run"
    restore(out, earlier_run)
    assert any(n.endswith(".png") for n in earlier_run)
    proc = cli("run", "cornering", "--layout", "oe",
               "--pneumatics-fmu", str(third_party_fmu("failing")), "--fmu-dir", fmu_dir,
               "--out", str(out), "--quiet", env=env_with(tmp_path))
    assert proc.returncode == 1
    assert sorted(os.listdir(out)) == [".pneumaroll-output", "result.partial.csv", "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["failed_at_s"] == pytest.approx(3.0)
    assert leftovers(tmp_path, "run") == [] and own_temp_folders(tmp_path) == []


def test_a_folder_of_other_files_is_not_replaced(tmp_path, fmu_dir):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    proc = cli("run", "static", "--layout", "oe", "--stop-time", "1", "--fmu-dir", fmu_dir,
               "--out", str(out), "--quiet", env=env_with(tmp_path))
    assert proc.returncode == 2 and "not a pneumaroll result" in one_line(proc)
    assert os.listdir(out) == ["thesis.tex"]


# ------------------------------------------------------------------------------ the lock
def test_a_second_run_into_a_held_folder_is_refused(tmp_path, fmu_dir, third_party_fmu):
    out = tmp_path / "run"
    first = subprocess.Popen([*CLI, "run", "cornering", "--layout", "oe", "--fmu-dir", fmu_dir,
                              "--pneumatics-fmu", str(third_party_fmu("hanging")),
                              "--set", "pneumatics.hang_at=0.5", "--out", str(out), "--quiet"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env_with(tmp_path))
    try:
        wait_for(lambda: leftovers(tmp_path, "run"), first, "the first run's staging folder")
        second = cli("run", "static", "--layout", "oe", "--stop-time", "1", "--fmu-dir", fmu_dir,
                     "--out", str(out), "--quiet", env=env_with(tmp_path))
        assert second.returncode == 2
        assert f"in use by another pneumaroll run (pid {first.pid})" in one_line(second)
        assert first.poll() is None  # the first run is untouched by the refusal
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    assert not out.exists()  # killed before its commit: nothing that looks like a result
    # The kernel released the dead holder's lock; the next run cleans its staging folder.
    third = cli("run", "static", "--layout", "oe", "--stop-time", "1", "--fmu-dir", fmu_dir,
                "--out", str(out), "--quiet", env=env_with(tmp_path))
    assert third.returncode == 0, third.stderr
    assert leftovers(tmp_path, "run") == []
    assert own_temp_folders(tmp_path) == []  # the killed run's extracted FMUs too


def test_a_second_sweep_into_a_held_folder_is_refused(tmp_path, fmu_dir):
    from pneumaroll.orchestrator.records.outdir import FolderLock
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "sweep"
    out.mkdir()
    with FolderLock(out):
        proc = cli("sweep", str(spec), "--out", str(out), "--fmu-dir", fmu_dir, "--quiet",
                   "--no-plots", env=env_with(tmp_path))
    assert proc.returncode == 2
    assert f"in use by another pneumaroll run (pid {os.getpid()})" in one_line(proc)
    assert os.listdir(out) == []


# ------------------------------------------------------------------------------ Ctrl-C
def _interrupt(args, env, after_cpu_s, staged_in, hangs=False, sig=signal.SIGINT):
    """Run the CLI, wait until its run is under way (its output folder staged and an FMU
    extracted into its temporary directory: the Ctrl-C handler is in place), then until it
    has used ``after_cpu_s`` more seconds of CPU time (``hangs``: until it sleeps inside a
    step that never returns), and send ``sig``.  Events and CPU time,
    not wall time: on a busy machine the same wall time may be no progress at all."""
    proc = subprocess.Popen([*CLI, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)
    tmp = Path(env["TMPDIR"])
    wait_for(lambda: any("staging" in n for n in os.listdir(staged_in))
             and any(n.startswith("pneumaroll-") for n in os.listdir(tmp)),
             proc, "a run under way")
    if hangs:
        wait_idle(proc)
    else:
        wait_cpu(proc, after_cpu_s)
    proc.send_signal(sig)
    out, err = proc.communicate()
    return proc.returncode, err


@pytest.mark.parametrize("trial", range(5))
def test_ctrl_c_during_a_run_is_recorded_as_interrupted(tmp_path, fmu_dir, trial):
    """SIGINT at different moments of a real run (the main thread is almost always inside the
    FMU's Python code): never an FMU failure, always the partial result."""
    out = tmp_path / "run"
    code, err = _interrupt(["run", "cornering", "--layout", "oe", "--stop-time", "600",
                            "--fmu-dir", fmu_dir, "--out", str(out), "--quiet"],
                           env_with(tmp_path), 0.3 + 0.37 * trial, tmp_path)
    assert code == 130, err
    first = err.strip().splitlines()[0]
    assert first.startswith("pneumaroll run: interrupted at t = ") and "fatal" not in err, err
    t_stop = float(first.split("t = ")[1].split(" s")[0])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["failed_at_s"] == pytest.approx(t_stop)
    data = read_csv(str(out / "result.partial.csv"))
    assert data["time"][-1] == pytest.approx(t_stop) and np.all(np.diff(data["time"]) > 0)
    assert not (out / "result.csv").exists()
    assert own_temp_folders(tmp_path) == []


@pytest.mark.parametrize("hanging", [False, True])
def test_sigterm_is_handled_like_ctrl_c(tmp_path, fmu_dir, third_party_fmu, hanging):
    """SIGTERM (a service manager's stop, ``kill``) ends the run with its partial result,
    status interrupted, exit 143, also inside a step that never returns."""
    out = tmp_path / "run"
    extra = (["--pneumatics-fmu", str(third_party_fmu("hanging")), "--set",
              "pneumatics.hang_at=0.5"] if hanging else ["--stop-time", "600"])
    code, err = _interrupt(["run", "cornering", "--layout", "oe", "--fmu-dir", fmu_dir,
                            "--out", str(out), "--quiet", *extra], env_with(tmp_path),
                           None if hanging else 1.5, tmp_path, hangs=hanging, sig=signal.SIGTERM)
    assert code == 143, err
    assert err.startswith("pneumaroll run: terminated (SIGTERM) at t = "), err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and "SIGTERM" in summary["message"]
    assert (out / "result.partial.csv").exists() and not (out / "result.csv").exists()
    assert leftovers(tmp_path, "run") == [] and own_temp_folders(tmp_path) == []


def test_ctrl_c_inside_a_step_that_never_returns(tmp_path, fmu_dir, third_party_fmu):
    out = tmp_path / "run"
    start = time.monotonic()
    code, err = _interrupt(["run", "cornering", "--layout", "oe", "--fmu-dir", fmu_dir,
                            "--pneumatics-fmu", str(third_party_fmu("hanging")),
                            "--set", "pneumatics.hang_at=0.5", "--out", str(out), "--quiet"],
                           env_with(tmp_path), None, tmp_path, hangs=True)
    assert code == 130, err
    assert time.monotonic() - start < scaled(30)  # the watchdog's grace, not the FMU's hour
    assert err.startswith("pneumaroll run: interrupted at t = 0.5 s"), err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert read_csv(str(out / "result.partial.csv"))["time"][-1] == pytest.approx(0.5)
    assert leftovers(tmp_path, "run") == [] and own_temp_folders(tmp_path) == []


def test_ctrl_c_during_compare_leaves_a_report_of_what_ran(tmp_path, fmu_dir):
    out = tmp_path / "cmp"
    code, err = _interrupt(["compare", "cornering", "s-turn", "--fmu-dir", fmu_dir, "--out", str(out),
                            "--quiet", "--step", "0.0001"], env_with(tmp_path), 2.0, tmp_path)
    assert code == 130, err
    statuses = {f"{p.parent.parent.name}/{p.parent.name}": json.loads(p.read_text())["status"]
                for p in out.glob("*/*/summary.json")}
    assert "interrupted" in statuses.values(), (err, sorted(str(p) for p in out.rglob("*")))
    assert set(statuses.values()) <= {"finished", "interrupted"}
    report = (out / "report.md").read_text()
    assert "Incomplete (interrupted)" in report and "Not run: " in report and "s-turn balanced" in report


def _start_with_sigint_ignored():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.slow
@pytest.mark.parametrize("ignored_at_start", [False, True])
def test_ctrl_c_in_the_terminal_of_a_sweep(tmp_path, fmu_dir, ignored_at_start):
    """SIGINT to the whole process group, as a terminal sends it: workers included.  The sweep
    ends with 130 and no traceback; its manifest records the invocation as interrupted with
    the counts of the cases it recorded, and those cases finished (not killed mid-case).  The
    same when the sweep was started with SIGINT ignored, as a non-interactive shell starts a
    background job (Python would keep it ignored, and the sweep would run on)."""
    spec = tmp_path / "spec.toml"
    spec.write_text('scenario = "cornering"\nstop_time = 2.5\nstep = 0.002\n[parameters]\n'
                    '"pneumatics.hose_diameter" = [0.006, 0.008, 0.01016]\n'
                    '"pneumatics.dead_band" = [0.004, 0.008]\n')
    out = tmp_path / "sweep"
    proc = subprocess.Popen([*CLI, "sweep", str(spec), "--out", str(out), "--workers", "2",
                             "--fmu-dir", fmu_dir, "--quiet", "--no-plots"], start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env_with(tmp_path),
                            preexec_fn=_start_with_sigint_ignored if ignored_at_start else None)
    wait_for(lambda: len(list(out.glob("cases/*/summary.json"))) >= 2, proc, "two cases recorded")
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate()
    assert proc.returncode == 130 and "Traceback" not in err, err
    recorded = [json.loads(p.read_text()) for p in out.glob("cases/*/summary.json")]
    invocation = json.loads((out / "manifest.json").read_text())["invocations"][0]
    assert invocation["state"] == "interrupted"
    assert sum(invocation["counts"].values()) == len(recorded) < 12
    assert {r["status"] for r in recorded} == {"finished"}


# -------------------------------------------------------------------------- time limit
def test_time_limit_ends_a_hanging_step(tmp_path, fmu_dir, third_party_fmu):
    out = tmp_path / "run"
    start = time.monotonic()
    proc = cli("run", "cornering", "--layout", "oe", "--fmu-dir", fmu_dir, "--pneumatics-fmu",
               str(third_party_fmu("hanging")), "--set", "pneumatics.hang_at=0.3",
               "--time-limit", "10", "--out", str(out), "--quiet", env=env_with(tmp_path), timeout=120)
    # The limit counts from the process start: 10 s leave room for start-up on a loaded machine.
    assert proc.returncode == 2, proc.stderr
    assert time.monotonic() - start < scaled(30)  # the limit and the grace, not the FMU's hour
    assert "exceeded the time limit of 10 s at t = 0.3 s" in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "timeout" and summary["failed_at_s"] == pytest.approx(0.3)
    assert read_csv(str(out / "result.partial.csv"))["time"][-1] == pytest.approx(0.3)
    assert own_temp_folders(tmp_path) == []


def test_time_limit_ends_a_slow_run_between_steps(tmp_path, fmu_dir, third_party_fmu):
    out = tmp_path / "run"
    proc = cli("run", "cornering", "--layout", "oe", "--fmu-dir", fmu_dir, "--pneumatics-fmu",
               str(third_party_fmu("hanging")), "--set", "pneumatics.step_delay=0.002",
               "--step", "0.005", "--time-limit", "10", "--out", str(out), "--quiet",
               env=env_with(tmp_path), timeout=120)
    assert proc.returncode == 2, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "timeout" and "did not return" not in summary["message"]
    t_stop = summary["failed_at_s"]
    # 2 ms of sleep per 5 ms step: at most 5000 steps (25 s) fit into the 10 s limit, which
    # counts start-up too; the 60 s run was stopped well before its end.
    assert 0 < t_stop <= 10 / 0.002 * 0.005
    assert read_csv(str(out / "result.partial.csv"))["time"][-1] == pytest.approx(t_stop)


def test_time_limit_of_compare(tmp_path, fmu_dir):
    out = tmp_path / "cmp"
    # At a 1 ms step the 60 s cornering takes several seconds: the limit falls inside its first run.
    proc = cli("compare", "cornering", "s-turn", "--fmu-dir", fmu_dir, "--out", str(out), "--quiet",
               "--step", "0.001", "--time-limit", "1", env=env_with(tmp_path))
    assert proc.returncode == 2, proc.stderr
    assert "exceeded the time limit of 1 s" in proc.stderr
    assert "Incomplete (timeout)" in (out / "report.md").read_text()
    assert json.loads((out / "cornering" / "oe" / "summary.json").read_text())["status"] == "timeout"


# --------------------------------------------------------------- unwritable, full disk
@pytest.fixture
def tmpfs(tmp_path):
    """Mount a tmpfs (root only); yields a function ``mount(options) -> folder``."""
    mounted = []

    def mount(options):
        if os.geteuid() != 0:
            pytest.skip("mounting a tmpfs needs root")
        point = tmp_path / f"fs{len(mounted)}"
        point.mkdir()
        proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(point)],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
        mounted.append(point)
        return point
    yield mount
    for point in mounted:
        subprocess.run(["umount", "-l", str(point)], capture_output=True)


def _refused_before_simulating(proc, phrase):
    assert proc.returncode == 2, proc.stderr
    assert phrase in one_line(proc)


def test_output_under_a_file_is_refused_before_simulating(tmp_path, fmu_dir):
    (tmp_path / "afile").write_text("x")
    for out in (tmp_path / "afile" / "run", tmp_path / "afile"):
        start = time.monotonic()
        proc = cli("run", "cornering", "--layout", "oe", "--stop-time", "600", "--fmu-dir", fmu_dir,
                   "--out", str(out), "--quiet", env=env_with(tmp_path))
        _refused_before_simulating(proc, str(out))
        assert time.monotonic() - start < scaled(60)  # a 600 s run takes minutes: it never started


def test_read_only_folder_is_refused_before_simulating(tmp_path, fmu_dir):
    parent = tmp_path / "ro"
    parent.mkdir()
    parent.chmod(0o555)
    try:
        if os.access(parent, os.W_OK):
            pytest.skip("chmod does not bind for root")
        proc = cli("run", "cornering", "--layout", "oe", "--stop-time", "600", "--fmu-dir", fmu_dir,
                   "--out", str(parent / "run"), "--quiet", env=env_with(tmp_path))
        _refused_before_simulating(proc, "Permission denied")
    finally:
        parent.chmod(0o755)


def test_read_only_file_system_is_refused_before_simulating(tmp_path, fmu_dir, tmpfs):
    point = tmpfs("ro,size=64k")
    proc = cli("run", "cornering", "--layout", "oe", "--stop-time", "600", "--fmu-dir", fmu_dir,
               "--out", str(point / "run"), "--quiet", env=env_with(tmp_path))
    _refused_before_simulating(proc, "Read-only file system")
    # The mount point itself cannot be replaced by a folder swap: refused as such.
    proc = cli("run", "cornering", "--layout", "oe", "--stop-time", "600", "--fmu-dir", fmu_dir,
               "--out", str(point), "--quiet", env=env_with(tmp_path))
    _refused_before_simulating(proc, "is a mount point")


def test_full_file_system_keeps_the_earlier_run(tmp_path, fmu_dir, tmpfs, earlier_run):
    point = tmpfs("size=1m")
    out = point / "run"
    restore(out, earlier_run)  # with its manifest: a folder pneumaroll may replace
    before = folder_state(out)
    filler = point / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT)
    try:
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError:
        pass
    os.ftruncate(fd, os.fstat(fd).st_size - 40_960)  # 40 kB: the probe fits, a result does not
    os.close(fd)
    proc = cli("run", "cornering", "--layout", "oe", "--stop-time", "5", "--fmu-dir", fmu_dir,
               "--out", str(out), "--quiet", env=env_with(tmp_path))
    assert proc.returncode == 2, proc.stderr
    line = one_line(proc)
    assert "No space left on device" in line and "the previous run there is unchanged" in line
    assert folder_state(out) == before
    assert leftovers(point, "run") == []


def test_disk_full_while_writing_is_one_line_and_keeps_the_earlier_run(tmp_path, fmu_dir, earlier_run):
    out = tmp_path / "run"
    restore(out, earlier_run)
    proc = patched("disk-full", "run", "cornering", "--layout", "oe", "--stop-time", "2",
                   "--fmu-dir", fmu_dir, "--out", str(out), "--quiet", env=env_with(tmp_path))
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "No space left on device" in lines[0] and "unchanged" in lines[0]
    assert folder_state(out) == earlier_run
    assert leftovers(tmp_path, "run") == []


@pytest.mark.slow
def test_disk_full_during_compare_keeps_the_earlier_comparison(tmp_path, fmu_dir):
    out = tmp_path / "cmp"
    first = cli("compare", "static", "--fmu-dir", fmu_dir, "--out", str(out), "--quiet",
                env=env_with(tmp_path))
    assert first.returncode == 0, first.stderr
    before = folder_state(out)
    proc = patched("disk-full", "compare", "static", "--fmu-dir", fmu_dir, "--out", str(out),
                   "--quiet", env=env_with(tmp_path))
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "No space left on device" in lines[0] and "unchanged" in lines[0]
    assert folder_state(out) == before and leftovers(tmp_path, "cmp") == []


@pytest.mark.slow
def test_disk_full_during_a_sweep_is_one_line_and_records_no_case(tmp_path, fmu_dir):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "sweep"
    proc = patched("disk-full-text", "sweep", str(spec), "--out", str(out), "--workers", "1",
                   "--fmu-dir", fmu_dir, "--quiet", "--no-plots", env=env_with(tmp_path))
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2 and "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"cannot write to sweep folder {str(out)!r}") and "No space left" in last
    assert not list(out.glob("cases/*/summary.json"))  # nothing recorded as done
    invocation = json.loads((out / "manifest.json").read_text())["invocations"][0]
    assert invocation["state"] == "failed" and "No space left" in invocation["message"]


# ------------------------------------------------------------------------ broken FMUs
def _variant(src, dst, edit=None, drop=None):
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if drop and item.filename.startswith(drop):
                continue
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml" and edit:
                data = edit(data)
            zout.writestr(item, data)
    return dst


def _model_exchange_only(md):
    """The CoSimulation element (self-closed, or with its SourceFiles) as a ModelExchange one
    of the same model identifier."""
    import re
    element = re.search(rb"<CoSimulation\b[^>]*?(/>|>.*?</CoSimulation>)", md, re.S)
    identifier = re.search(rb'modelIdentifier="[^"]*"', element.group(0)).group(0)
    return md[:element.start()] + b"<ModelExchange " + identifier + b"/>" + md[element.end():]


def _x_ml_a_parameter(md):
    i = md.index(b'name="x_ml"')
    end = md.index(b"</ScalarVariable>", i)
    return md[:i] + md[i:end].replace(b'causality="input" variability="continuous"',
                                      b'causality="parameter" variability="tunable"') + md[end:]


BROKEN = {
    "malformed": (dict(edit=lambda md: md[: len(md) // 2]), "not well-formed XML"),
    "no-binary": (dict(drop="binaries/"), "no binary for this platform"),
    "fmi3": (dict(edit=lambda md: md.replace(b'fmiVersion="2.0"', b'fmiVersion="3.0"')), "FMI 3.0"),
    "model-exchange": (dict(edit=_model_exchange_only), "Model Exchange interface only"),
    "wrong-causality": (dict(edit=_x_ml_a_parameter), "'x_ml' in wrong-causality.fmu is parameter, needs input"),
}


@pytest.mark.parametrize("kind", list(BROKEN))
def test_broken_fmu_files_are_one_line_and_leave_nothing(tmp_path, fmus, fmu_dir, kind):
    change, phrase = BROKEN[kind]
    bad = _variant(fmus["PneumaticSuspensionOE"], tmp_path / f"{kind}.fmu", **change)
    proc = cli("run", "static", "--layout", "oe", "--pneumatics-fmu", str(bad), "--fmu-dir", fmu_dir,
               "--out", str(tmp_path / "run"), "--quiet", env=env_with(tmp_path))
    assert proc.returncode == 2
    line = one_line(proc)
    assert phrase in line and f"{kind}.fmu" in line
    assert own_temp_folders(tmp_path) == []
    assert not (tmp_path / "run").exists() and leftovers(tmp_path, "run") == []


def test_a_sweep_refuses_a_broken_fmu_before_any_case(tmp_path, fmus):
    folder = tmp_path / "fmus"
    folder.mkdir()
    for name, path in fmus.items():
        (folder / path.name).write_bytes(path.read_bytes())
    _variant(fmus["TruckMultibody"], folder / "TruckMultibody.fmu", **BROKEN["fmi3"][0])
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    proc = cli("sweep", str(spec), "--out", str(tmp_path / "sweep"), "--fmu-dir", str(folder), "--quiet",
               "--no-plots", env=env_with(tmp_path))
    assert proc.returncode == 2
    assert "TruckMultibody.fmu" in one_line(proc) and "FMI 3.0" in proc.stderr
    assert not list((tmp_path / "sweep").glob("cases/*"))
    assert own_temp_folders(tmp_path) == []


# -------------------------------------------------------------------------------- leaks
def test_clean_dead_removes_only_own_folders_of_dead_processes(tmp_path):
    from pneumaroll.orchestrator.records.temp_folders import clean_dead
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    names = {f"pneumaroll-TruckMultibody-{dead}-abc123": False,     # extraction, dead: removed
             f"pneumaroll-build-{dead}-x_y": False,                  # build staging, dead
             f"pneumaroll-stage_TruckMultibody-{dead}-q1": False,    # build stage, dead
             f"pneumaroll-TruckMultibody-{os.getppid()}-abc": True,  # a living process
             "pneumaroll-TruckMultibody-abcdefgh": True,             # earlier naming, new
             "pneumaroll-TruckMultibody-old_xyz8": False,            # earlier naming, 8 days old
             "pneumaroll_build_k3j2h1g0": False,                     # earlier build staging, old
             f"someone-else-{dead}-abc": True}
    for name in names:
        (tmp_path / name).mkdir()
        (tmp_path / name / "file").write_text("x")
    week_ago = time.time() - 8 * 24 * 3600
    for name in ("pneumaroll-TruckMultibody-old_xyz8", "pneumaroll_build_k3j2h1g0"):
        os.utime(tmp_path / name, (week_ago, week_ago))
    removed = {p.name for p in clean_dead(tmp_path)}
    assert removed == {n for n, kept in names.items() if not kept}
    assert {p.name for p in tmp_path.iterdir()} == {n for n, kept in names.items() if kept}


def test_extraction_folders_carry_the_pid_and_go_at_exit(tmp_path, fmus):
    code = textwrap.dedent(f"""
        import os, tempfile
        from pneumaroll.orchestrator.engine.fmu import extract_once
        target, _, _ = extract_once({str(fmus['TruckMultibody'])!r})
        name = os.path.basename(target)
        assert name.startswith(f"pneumaroll-TruckMultibody-{{os.getpid()}}-"), name
        assert os.path.dirname(target) == tempfile.gettempdir()
        print(name)
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env_with(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert own_temp_folders(tmp_path) == []


# ---------------------------------------------------------------- FMU folder and cache
# The CLI of an installed package (not a checkout, whose runs use its build/fmus).
INSTALLED_CLI = ["-c", "import sys; from pneumaroll.orchestrator.inputs import fmu_files; "
                 "fmu_files.checkout_fmu_dir = lambda: None; "
                 "from pneumaroll.orchestrator.cli import main; sys.exit(main(sys.argv[1:]))"]


@pytest.mark.slow
def test_fmus_are_built_once_into_the_per_user_cache(tmp_path):
    from pneumaroll.fmus.builder.build import source_hash
    env = env_with(tmp_path, XDG_CACHE_HOME=str(tmp_path / "cache"))

    def cli(*args, **kw):
        return subprocess.run([sys.executable, *INSTALLED_CLI, *args], capture_output=True,
                              text=True, timeout=600, **kw)
    # Not --quiet: that silences the build's progress lines, which this run is to show.
    first = cli("run", "static", "--layout", "oe", "--stop-time", "1", "--out", str(tmp_path / "a"),
                env=env, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    cache = tmp_path / "cache" / "pneumaroll" / "fmus" / source_hash()
    # One line names the cache; then one progress line as each FMU starts and one as it ends
    # (the first win64 compilation on a machine builds zig's MinGW library for minutes).
    lines = [line for line in first.stderr.strip().splitlines() if line.strip()]
    assert str(cache) in lines[0] and "building the FMUs" in lines[0], first.stderr
    progress = [line for line in lines[1:] if line.startswith(("pneumaroll.build: ",
                                                               "pneumaroll.build.kernels: "))]
    bar = [line for line in lines[1:] if line.startswith("static oe: ")]  # the run's own
    assert len(progress) + len(bar) == len(lines) - 1 and "Traceback" not in first.stderr
    # The native FMUs compile no network kernels of their own; the first FMU's line names the
    # win64 compilation before anything is built.
    first_built = next(k for k, line in enumerate(progress) if line.startswith("pneumaroll.build: built "))
    assert any("win64" in line for line in progress[:first_built])
    from pneumaroll.fmus.builder.build import FMUS
    assert sum(line.startswith("pneumaroll.build: built ") for line in progress) == len(FMUS)
    assert sorted(p.name for p in cache.glob("*.fmu")) == sorted(f"{name}.fmu" for name in FMUS)
    second = cli("run", "static", "--layout", "balanced", "--stop-time", "1",
                 "--out", str(tmp_path / "b"), "--quiet", env=env, cwd=tmp_path)
    assert second.returncode == 0 and second.stderr == ""
    used = json.loads((tmp_path / "b" / "summary.json").read_text())["fmus"]["truck"]["path"]
    assert Path(used).parent == cache
    # Nothing was built into the directory the user stands in, nothing left in the temp dir.
    assert not (tmp_path / "build").exists() and own_temp_folders(tmp_path) == []


@pytest.mark.parametrize("where", ["missing", "empty"])
def test_an_explicit_fmu_dir_without_fmus_is_an_error(tmp_path, where):
    folder = tmp_path / "nonexistent" / "x" / "y"
    if where == "empty":
        folder.mkdir(parents=True)
    proc = cli("run", "static", "--layout", "oe", "--fmu-dir", str(folder), "--out", str(tmp_path / "o"),
               env=env_with(tmp_path))
    assert proc.returncode == 2
    line = one_line(proc)
    assert str(folder) in line and ("does not exist" if where == "missing" else "has no TruckMultibody.fmu") in line
    assert folder.exists() == (where == "empty") and not (tmp_path / "o").exists()


def test_compare_without_a_judged_scenario_says_so(tmp_path, fmu_dir):
    out = tmp_path / "cmp"
    proc = cli("compare", "static", "valve-bench", "--fmu-dir", fmu_dir, "--out", str(out), "--quiet",
               env=env_with(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert "No paper conclusion was checked" in proc.stdout
    assert "static and valve-bench are not judged." in proc.stdout
    report = (out / "report.md").read_text()
    assert report.startswith("# pneumaroll: comparison (no paper conclusion checked)")
    assert "No paper conclusion was checked" in report and "## 1." not in report
    assert json.loads((out / "verdicts.json").read_text()) == []


def test_a_commit_cut_between_two_renames_is_undone_by_the_next_run(tmp_path, monkeypatch):
    """Where the atomic exchange is missing, the previous run is moved aside first; a process
    killed right then (simulated: the folder as it would leave it, with a dead pid) has its
    previous run put back by the next one, and a completed fallback commit swaps the runs."""
    from pneumaroll.orchestrator.records import outdir
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    target = tmp_path / "run"
    aside = tmp_path / f".run.pneumaroll-previous-{dead}"
    aside.mkdir()
    (aside / "summary.json").write_text('{"status": "finished"}')
    outdir.write_manifest(aside, "run")  # as the killed run's commit had left it
    (tmp_path / f".run.pneumaroll-staging-{dead}-abcd1234").mkdir()  # its new run, unfinished
    monkeypatch.setattr(outdir, "_exchange", lambda a, b: False)
    with outdir.OutputFolder(target) as folder:
        assert (target / "summary.json").read_text() == '{"status": "finished"}'
        assert leftovers(tmp_path, "run") == sorted([folder.staging.name, ".run.pneumaroll-lock"])
        (folder.staging / "result.csv").write_text("new")
        folder.commit()
    assert sorted(os.listdir(target)) == [".pneumaroll-output", "result.csv"]
    assert leftovers(tmp_path, "run") == []
