"""Sweeps on Dask: specs, agreement with single runs, failures as data, a killed worker,
interrupt and resume.

The cluster tests share one LocalCluster of two worker processes; cases are short (cornering
to 1-2.5 s at H = 2 ms) so that the file runs in about a minute.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from processes import scaled, wait_for

from pneumaroll.orchestrator import cli
from pneumaroll.orchestrator.sweep import SweepError, load_spec, run_sweep
from pneumaroll.orchestrator.sweep.spec import key_figure_names
from pneumaroll.orchestrator.sweep.store import read_case, read_table

SHORT = """
scenario = "cornering"
layouts = {layouts}
stop_time = {stop}
step = 0.002
"""


def write_spec(tmp_path, body, stop=2.5, name="spec.toml", layouts=("oe", "balanced")):
    path = tmp_path / name
    path.write_text(SHORT.format(stop=stop, layouts=list(layouts)).replace("'", '"') + body)
    return path


@pytest.fixture(scope="module")
def fmu_dir(fmus):
    return str(next(iter(fmus.values())).parent)


@pytest.fixture(scope="module")
def client(fmu_dir):
    from distributed import Client, LocalCluster
    os.environ["PNEUMAROLL_FMU_DIR"] = fmu_dir  # the sweep's default FMU folder
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as c:
        yield c


# ------------------------------------------------------------------ specs (no cluster)
MIXED = """
[parameters]
"pneumatics.hose_diameter" = {start = 0.006, stop = 0.01, num = 3}
"pneumatics.dead_band" = ["4 mm", "8 mm"]
[[cases]]
"pneumatics.hose_diameter" = 0.006      # no dead band: each layout's default, a new case
[[cases]]
"pneumatics.hose_diameter" = 0.006
"pneumatics.dead_band" = 0.004          # a grid point again: counted once
[random]
n = 3
seed = 7
[random.parameters]
"truck.r_phi" = {min = 0.75, max = 1.3}
"""


def test_grid_cases_and_random_expand_and_dedupe(tmp_path):
    spec = load_spec(write_spec(tmp_path, MIXED))
    # 3 x 2 grid + 1 new explicit case + 3 random, each for two layouts
    assert len(spec.cases) == (6 + 1 + 3) * 2
    assert len({c.id for c in spec.cases}) == len(spec.cases)
    grid = [c for c in spec.cases if "truck.r_phi" not in c.parameters]
    assert sorted({c.parameters["pneumatics.hose_diameter"] for c in grid}) == pytest.approx([0.006, 0.008, 0.01])
    # The explicit case without a dead band runs each layout's own default (OE 8 mm, balanced 4 mm).
    lone = [c for c in grid if "pneumatics.dead_band" not in c.parameters]
    assert {c.layout: c.values["pneumatics.dead_band"] for c in lone} == {"oe": 0.008, "balanced": 0.004}
    # Random samples are reproducible from the seed and differ with another seed.
    again = load_spec(tmp_path / "spec.toml")
    assert [c.id for c in again.cases] == [c.id for c in spec.cases]
    other = load_spec(write_spec(tmp_path, MIXED.replace("seed = 7", "seed = 8"), name="other.toml"))
    r = lambda s: sorted(c.parameters["truck.r_phi"] for c in s.cases if "truck.r_phi" in c.parameters)
    assert r(other) != r(spec) and all(0.75 <= v <= 1.3 for v in r(spec))


@pytest.mark.parametrize("body, message", [
    ('[parameters]\n"pneumatics.hose_diameterr" = [0.006]\n', "did you mean 'pneumatics.hose_diameter'"),
    ('[parameters]\n"truck.rphi" = [1.0]\n', "did you mean 'truck.r_phi'"),
    ('[parameter]\n"truck.r_phi" = [1.0]\n', "did you mean 'parameters'"),
    ('[parameters]\n"pneumatics.dead_band" = ["4 blorps"]\n', "unknown unit"),
    ('[parameters]\n"pneumatics.dead_band" = [-0.004]\n', "dead_band"),
    ('[parameters]\n"scenario.a_y.amplitud" = [-1.0]\n', "did you mean 'amplitude'"),
    ('figures = ["peak_rol_deg"]\n', "did you mean 'peak_roll_deg'"),
    ('[random]\nn = 3\n[random.parameters]\n"truck.r_phi" = {min = 1, max = 2}\n', "seed"),
])
def test_bad_specs_name_the_file_and_key(tmp_path, body, message):
    path = write_spec(tmp_path, body)
    with pytest.raises(SweepError) as info:
        load_spec(path)
    assert str(path) in str(info.value) and message in str(info.value)


def test_cli_bad_spec_exits_2_with_one_line(tmp_path, capsys):
    path = write_spec(tmp_path, '[parameters]\n"pneumatics.V00" = [0.01]\n')
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "did you mean 'pneumatics.V0'" in err
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ on a LocalCluster
@pytest.mark.slow
def test_sweep_rows_match_single_runs(tmp_path, client, fmu_dir):
    spec = load_spec(write_spec(tmp_path, """
[parameters]
"pneumatics.hose_diameter" = [0.006, 0.01016]
"pneumatics.dead_band" = ["4 mm", "8 mm"]
"""))
    assert len(spec.cases) == 8
    out = run_sweep(spec, tmp_path / "sweep", client=client, progress=False)
    df = read_table(out["table"])
    assert len(df) == 8 and set(df["status"]) == {"finished"}
    for column in ["pneumatics.hose_diameter", "pneumatics.dead_band", "status", "message",
                   "wall_time_s", *key_figure_names()]:
        assert column in df.columns
    assert (df["wall_time_s"] > 0).all()
    # Same cases through 'pneumaroll run': every key figure identical (instances reused with
    # fmi2Reset on the workers must give what fresh instances give).
    for values in df.to_dict("records"):
        single = tmp_path / f"single-{values['case_id']}"
        assert cli.main(["run", "cornering", "--layout", values["layout"], "--quiet",
                         "--stop-time", "2.5", "--step", "0.002", "--fmu-dir", fmu_dir,
                         "--set", f"pneumatics.hose_diameter={values['pneumatics.hose_diameter']!r}",
                         "--set", f"pneumatics.dead_band={values['pneumatics.dead_band']!r}",
                         "--out", str(single)]) == 0
        ref = json.loads((single / "summary.json").read_text())
        for name in key_figure_names():
            # None, or not made for this run (the thresholds need a lift-off): NaN in the table
            if ref.get(name) is None:
                assert values[name] != values[name]  # NaN in the table
            else:
                assert values[name] == pytest.approx(ref[name], rel=1e-12, abs=1e-15), name
        # The validity warnings column: as many as the single run reports (none here).
        assert values["n_warnings"] == len(ref["warnings"]) == 0
    # The layouts differ where the physics says they must: OE rolls more with wide hoses.
    wide = df[df["pneumatics.hose_diameter"] > 0.01]
    assert wide[wide.layout == "oe"]["peak_roll_deg"].min() > wide[wide.layout == "balanced"]["peak_roll_deg"].max()
    assert {p.name for p in out["plots"]} == {"peak_roll_deg.png", "roll_settling_time_s.png"}
    manifest = json.loads((tmp_path / "sweep" / "manifest.json").read_text())
    assert manifest["spec"]["text"] == spec.text
    assert set(manifest["versions"]) == {"client", "workers"}
    assert manifest["fmus"]["truck"]["sha256"]


def test_failures_and_timeouts_are_recorded_and_rerun(tmp_path, client):
    path = write_spec(tmp_path, """
time_limit = 0.4
[[cases]]
"pneumatics.hose_diameter" = 0.006
[[cases]]
"pneumatics.hose_diameter" = 0.008
[[cases]]
"pneumatics.max_substep" = 1e-6          # 2000 sub-steps per 2 ms step (2.5 million in all): about
                                          # 0.8 s of the native kernel, twice the limit (the others
                                          # take 0.05-0.1 s)
[[cases]]
"scenario.a_y.amplitude" = "-11 g"        # outside the truck's domain: the FMU discards
""", layouts=["oe"])
    spec = load_spec(path)
    assert len(spec.cases) == 4
    out = run_sweep(spec, tmp_path / "sweep", client=client, progress=False)
    df = read_table(out["table"])
    status = dict(zip(df["case_id"], df["status"]))
    by_param = {next(iter(c.parameters)): c.id for c in spec.cases
                if "pneumatics.hose_diameter" not in c.parameters}
    assert status[by_param["pneumatics.max_substep"]] == "timeout"
    assert status[by_param["scenario.a_y.amplitude"]] == "failed"
    assert sorted(status.values()) == ["failed", "finished", "finished", "timeout"]
    failed = read_case(tmp_path / "sweep", by_param["scenario.a_y.amplitude"])
    assert "outside the model's domain" in failed["message"]
    assert (tmp_path / "sweep" / "cases" / by_param["scenario.a_y.amplitude"] / "result.partial.csv").is_file()
    timeout = read_case(tmp_path / "sweep", by_param["pneumatics.max_substep"])
    # Stopped, not waited for: at its limit (plus a step or two, more on a busy machine) and
    # before the end of its run.
    assert "time limit" in timeout["message"] and 0.4 <= timeout["wall_time_s"] < 0.4 + scaled(3.0)
    assert timeout["failed_at_s"] < 2.5
    # Running again reruns exactly the two that did not finish.
    again = run_sweep(spec, tmp_path / "sweep", client=client, progress=False)
    assert sorted(again["submitted"]) == sorted(by_param.values())
    assert len(again["skipped"]) == 2


def test_a_killed_worker_does_not_lose_cases(tmp_path, client):
    spec = load_spec(write_spec(tmp_path, """
[parameters]
"pneumatics.hose_diameter" = [0.006, 0.008, 0.01016, 0.0127]
""", stop=4.0))
    assert len(spec.cases) == 8
    outcome, error = {}, []

    def target():
        try:
            outcome.update(run_sweep(spec, tmp_path / "sweep", client=client, progress=False))
        except BaseException as exc:  # noqa: BLE001 - re-raised in the test thread
            error.append(exc)

    thread = threading.Thread(target=target)
    thread.start()
    killed = victim = None
    seen = set()
    cases = tmp_path / "sweep" / "cases"
    deadline = time.monotonic() + scaled(60)
    while killed is None and time.monotonic() < deadline:
        under_way = cases.exists() and any(cases.glob("*/summary.json"))  # some case recorded
        for worker, keys in client.processing().items():
            fresh = [k for k in keys if str(k).startswith("pneumaroll-case-") and k not in seen]
            seen.update(keys)
            # Kill a worker just after it was given a new case (so that the case cannot
            # finish first), once the sweep is under way.
            if fresh and under_way and len(seen) > len(fresh):
                pid = client.run(os.getpid, workers=[worker])[worker]
                os.kill(pid, signal.SIGKILL)
                killed, victim = pid, str(fresh[0])
                break
        time.sleep(0.01)
    thread.join()
    assert not error, error
    assert killed is not None, "never caught a worker starting a case"
    df = read_table(outcome["table"])
    assert len(df) == 8 and set(df["status"]) == {"finished"}
    # The case the killed process was running was run again by another process.
    victim_id = next(cid for cid in df["case_id"] if victim.endswith(f"-{cid}"))
    rerun_by = df.set_index("case_id").loc[victim_id, "worker"]
    assert not rerun_by.endswith(f":{killed}")
    assert len(list(cases.iterdir())) == 8
    client.wait_for_workers(2, timeout=scaled(60))  # the nanny restarted it for the next tests


def test_interrupt_then_resume_runs_each_case_once(tmp_path, fmu_dir):
    spec_path = write_spec(tmp_path, """
[parameters]
"pneumatics.hose_diameter" = [0.006, 0.008, 0.01016]
"pneumatics.dead_band" = [0.004, 0.008]
""")
    n = len(load_spec(spec_path).cases)
    assert n == 12
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "pneumaroll.orchestrator.cli", "sweep", str(spec_path),
           "--out", str(out), "--workers", "2", "--fmu-dir", fmu_dir, "--quiet", "--no-plots"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: len(list(out.glob("cases/*/summary.json"))) >= 3, proc, "three cases recorded")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate()
    assert proc.returncode == 130, err
    first = {p.parent.name: json.loads(p.read_text()) for p in out.glob("cases/*/summary.json")}
    assert 3 <= len(first) < n, "interrupt came too late to test a resume"
    assert all(s["invocation"] == 0 and s["status"] == "finished" for s in first.values())
    table = read_table(next(out.glob("summary.*")))
    assert (table["status"] == "pending").sum() == n - len(first)

    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    first_run, second_run = manifest["invocations"]
    assert first_run["state"] == "interrupted" and second_run["state"] == "finished"
    # The interrupted invocation keeps the count of what it recorded before the interrupt.
    assert first_run["counts"] == {"finished": len(first)} and first_run.get("finished")
    # The second run submitted exactly the cases the first did not finish.
    assert sorted(second_run["submitted"]) == sorted(set(manifest["case_ids"]) - set(first))
    final = {p.parent.name: json.loads(p.read_text()) for p in out.glob("cases/*/summary.json")}
    assert len(final) == n and all(s["status"] == "finished" for s in final.values())
    for cid, summary in first.items():  # finished cases were not run again
        assert final[cid]["invocation"] == 0 and final[cid]["finished_at"] == summary["finished_at"]
    assert {s["invocation"] for cid, s in final.items() if cid not in first} == {1}
    assert set(read_table(next(out.glob("summary.*")))["status"]) == {"finished"}


def test_bench_spec_is_16_cases_half_each_layout():
    from pneumaroll.orchestrator.sweep.speedup import bench_spec
    spec = bench_spec(16)
    assert len(spec.cases) == 16
    assert sorted(c.layout for c in spec.cases).count("oe") == 8


@pytest.mark.slow
def test_runs_unchanged_on_a_separate_scheduler_and_workers(tmp_path, fmu_dir):
    """'dask scheduler' + 'dask worker' started elsewhere, with no FMU files in reach: the
    plugin ships them."""
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).with_name("dask"))
    env = {k: v for k, v in os.environ.items() if k != "PNEUMAROLL_FMU_DIR"}
    elsewhere = tmp_path / "worker-cwd"
    elsewhere.mkdir()
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], cwd=elsewhere, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    def listening():
        with socket.socket() as probe:
            return probe.connect_ex(("127.0.0.1", port)) == 0

    try:
        wait_for(listening, procs[0], "the scheduler listening")
        procs.append(subprocess.Popen([dask, "worker", address, "--nworkers", "2", "--nthreads", "1",
                                       "--no-dashboard", "--local-directory", str(elsewhere)],
                                      cwd=elsewhere, env=env, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
        from distributed import Client
        with Client(address) as probe:  # the workers registered (slow to start on a busy machine)
            probe.wait_for_workers(2, timeout=scaled(120))
        spec = write_spec(tmp_path, '[parameters]\n"pneumatics.dead_band" = [0.004, 0.008]\n', stop=1.0)
        proc = subprocess.run([sys.executable, "-m", "pneumaroll.orchestrator.cli", "sweep", str(spec),
                               "--out", str(tmp_path / "out"), "--scheduler", address,
                               "--fmu-dir", fmu_dir, "--quiet", "--no-plots"],
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
        assert manifest["invocations"][0]["scheduler"] == address
        assert len(manifest["versions"]["workers"]) == 2
        assert set(read_table(next((tmp_path / "out").glob("summary.*")))["status"]) == {"finished"}
        assert list(elsewhere.rglob("pneumaroll-fmus/*/TruckMultibody.fmu"))  # shipped, not shared
    finally:
        for p in reversed(procs):
            p.terminate()
            p.wait()


def test_fast_result_writer_is_byte_identical_to_fmpy(tmp_path):
    import numpy as np

    from pneumaroll.orchestrator.records import storage
    from pneumaroll.orchestrator.sweep.store import write_result_csv
    from pneumaroll.results import SimulationResult
    t = np.linspace(0.0, 1.0, 11)
    odd = np.array([0.1, np.nan, -0.0, 1e-5, 1e17, np.inf, -np.inf, 1 / 3, 5e-324, 123456.789, 0.0])
    result = SimulationResult.from_columns(t, {"truck.roll": odd, "pneumatics.p_ml": t * 7e5})
    storage.write_csv(tmp_path / "ref.csv", result)
    write_result_csv(tmp_path / "fast.csv", result)
    assert (tmp_path / "fast.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()


def test_tolerance_is_an_option_of_the_adaptive_master_only(tmp_path):
    adaptive = load_spec(write_spec(tmp_path, 'algorithm = "adaptive"\ntolerance = 1e-3\n',
                                    name="a.toml"))
    assert adaptive.master_options == {"tolerance": 1e-3}
    plain = load_spec(write_spec(tmp_path, 'algorithm = "adaptive"\n', name="b.toml"))
    assert plain.master_options == {}
    # The tolerance determines the result, so it is part of the case identity.
    assert {c.id for c in adaptive.cases}.isdisjoint(c.id for c in plain.cases)
    for algorithm in ("jacobi", "monolithic"):
        path = write_spec(tmp_path, f'algorithm = "{algorithm}"\ntolerance = 1e-3\n',
                          name=f"{algorithm}.toml")
        with pytest.raises(SweepError) as info:
            load_spec(path)
        assert f"{path}: tolerance" in str(info.value) and "adaptive" in str(info.value)


def test_adaptive_sweep_uses_its_tolerance(tmp_path, client, fmu_dir):
    """The tolerance reaches the workers: each case equals a single run with it, and the two
    tolerances give different results."""
    import numpy as np

    from pneumaroll.orchestrator import run
    from pneumaroll.units import DEG
    peaks = {}
    for tol in (1e-2, 1e-5):
        spec = load_spec(write_spec(tmp_path, f'algorithm = "adaptive"\ntolerance = {tol}\n',
                                    name=f"t{tol}.toml", layouts=["oe"]))
        df = read_table(run_sweep(spec, tmp_path / f"sweep-{tol}", client=client,
                                  progress=False, plots=False)["table"])
        single = run("cornering", "oe", algorithm="adaptive", step=0.002, stop_time=2.5,
                     master_options={"tolerance": tol}, fmu_dir=fmu_dir)
        peaks[tol] = float(df["peak_roll_deg"].iloc[0])
        assert peaks[tol] == pytest.approx(np.max(np.abs(single["truck.roll"])) / DEG, rel=1e-12)
    assert peaks[1e-2] != peaks[1e-5]


@pytest.mark.parametrize("name", ["cornering", "sustained-turn", "rollover"])
def test_the_headline_sweeps_vary_the_axles_stiffness_and_the_inertia_reading(name):
    """examples/headlines-*.toml (docs/results.md, "Which conclusions rest on assumptions"):
    4 stiffnesses x 2 readings of the roll inertia x 2 layouts, each figure a key figure."""
    examples = Path(__file__).resolve().parents[1] / "examples"
    spec = load_spec(examples / f"headlines-{name}.toml")
    assert len(spec.cases) == 16
    assert {c.parameters["truck.roll_inertia_about_cg"] for c in spec.cases} == {False, True}
    assert {c.parameters["truck.k_aux_roll"] for c in spec.cases} == {0.0, 1e5, 3e5, 1e6}
    assert set(spec.figures) <= set(key_figure_names())
