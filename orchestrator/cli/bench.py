"""``pneumaroll bench``: the options and the printing of :func:`.studies.bench.run_bench`."""
from __future__ import annotations

import json
import os
import sys

from ..engine.fmu import cleanup_extracted
from ..studies.bench import format_table, run_bench
from .argtypes import add_fmu_dir_option, add_stop_time_option, count, positive


def cmd_bench(args):
    log = None if args.json else (lambda m: print(f"  ... {m}", file=sys.stderr, flush=True))
    res = run_bench(args.scenario, step=args.step, stop_time=args.stop_time,
                    fmu_dir=args.fmu_dir, work_dir=args.work_dir, repeat=args.repeat, log=log)
    if not args.no_sweep:  # the sweep figure: 16 cornering cases on 1 and 2 Dask workers
        from ..sweep import bench_speedup
        if log:
            log("sweep: 16 cases on 1 and on 2 workers")
        res["sweep"] = bench_speedup(16, stop_time=min(args.stop_time or 4.0, 4.0), fmu_dir=args.fmu_dir)
    if args.json:
        print(json.dumps(res, indent=1))
    else:
        print(format_table(res))
        if "sweep" in res:
            sw = res["sweep"]
            print(f"sweep of {sw['sweep_cases']} cases: 1 worker {sw['sweep_1_worker_s']:.2f} s, "
                  f"2 workers {sw['sweep_2_workers_s']:.2f} s, speed-up {sw['sweep_speedup']:.2f}")
    # After the bench has loaded, run and unloaded a dozen pythonfmu libraries in this process,
    # the interpreter teardown aborts now and then ("corrupted double-linked list": measured in
    # 1 of 4 runs, always after the results were printed; plain runs exit cleanly), like the
    # exit-time aborts the README traces to pythonfmu's embedded-interpreter finalisation.
    # Everything is written: flush and leave without the teardown.
    sys.stdout.flush()
    sys.stderr.flush()
    cleanup_extracted()  # os._exit skips the atexit hook that would do it
    os._exit(0)


def register(subparsers):
    """Add the ``bench`` subcommand to the ``pneumaroll`` command line."""
    p = subparsers.add_parser("bench", help="time a coupled run against the FMI-exchange floor")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--scenario", default="cornering", help="vehicle scenario (default cornering)")
    p.add_argument("--step", type=positive, default=1e-3, help="communication step H [s] (default 1e-3)")
    add_stop_time_option(p)
    p.add_argument("--repeat", type=count, default=3,
                   help="repeat each timing, interleaved, keep the fastest (default 3: on a shared "
                        "machine single runs vary by 30 %%)")
    add_fmu_dir_option(p)
    p.add_argument("--work-dir", default="build/bench", help="where the floor FMUs are built")
    p.add_argument("--no-sweep", action="store_true", help="skip the Dask sweep speed-up figure")
    p.set_defaults(func=cmd_bench)
