"""The sweep speed-up of ``pneumaroll bench``: the same cases on 1 and on 2 worker processes.

Each measurement starts its LocalCluster first and times only the sweep itself (plugin
registration, FMU install and instantiation on the workers, every case, the client's file
writing), which is what a user waits for once a cluster is up.
"""
from __future__ import annotations

import tempfile
import time

from .spec import from_dict


def bench_spec(n_cases=16, stop_time=4.0):
    """A cornering sweep of ``n_cases`` cases (half OE, half balanced, distinct hoses)."""
    per_layout = max(1, n_cases // 2)
    hoses = [0.006 + 0.006 * i / max(1, per_layout - 1) for i in range(per_layout)]
    return from_dict({"scenario": "cornering", "layouts": ["oe", "balanced"],
                      "stop_time": stop_time, "parameters": {"pneumatics.hose_diameter": hoses}},
                     source="<bench>")


def time_sweep(spec, n_workers, fmu_dir=None):
    """Wall seconds of one sweep on a fresh LocalCluster of ``n_workers`` processes."""
    import logging

    from distributed import Client, LocalCluster

    from .client import quiet_distributed_logs, run_sweep
    quiet_distributed_logs()
    with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client, tempfile.TemporaryDirectory(prefix="pneumaroll-bench-") as out:
        client.wait_for_workers(n_workers)
        t0 = time.perf_counter()
        outcome = run_sweep(spec, out, client=client, fmu_dir=fmu_dir, progress=False, plots=False)
        elapsed = time.perf_counter() - t0
    if outcome["totals"].get("finished", 0) != len(spec.cases):
        raise RuntimeError(f"bench sweep did not finish every case: {outcome['totals']}")
    return elapsed


def bench_speedup(n_cases=16, stop_time=4.0, fmu_dir=None, repeat=2):
    """Time ``n_cases`` cornering cases on 1 and 2 workers (the best of ``repeat`` alternated
    runs each: the 2-core VMs this runs on have noisy neighbours, and the minimum is the least
    disturbed).

    Returns
    -------
    dict
        ``sweep_cases``, ``sweep_1_worker_s``, ``sweep_2_workers_s``, ``sweep_speedup``.
    """
    spec = bench_spec(n_cases, stop_time)
    one = two = float("inf")
    for _ in range(max(1, repeat)):  # alternated, so that a change of load hits both alike
        one = min(one, time_sweep(spec, 1, fmu_dir))
        two = min(two, time_sweep(spec, 2, fmu_dir))
    return {"sweep_cases": len(spec.cases), "sweep_1_worker_s": one, "sweep_2_workers_s": two,
            "sweep_speedup": one / two}
