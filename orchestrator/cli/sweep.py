"""The ``pneumaroll sweep`` sub-command (registered by :func:`register` from the CLI)."""
from __future__ import annotations

from pathlib import Path


def register(sub):
    """Add ``sweep`` to the CLI's sub-parsers."""
    p = sub.add_parser("sweep", help="parameter sweep on Dask (resumable)",
                       description="Run every case of a sweep spec on a Dask cluster; running the "
                                   "same command again runs only the missing or failed cases.")
    from ..sweep.spec import builtin_sweep_names
    p.add_argument("spec", help="sweep spec (.toml), or a built-in sweep by name "
                                f"({', '.join(builtin_sweep_names())})")
    p.add_argument("--out", help="output folder (default results/sweep-<spec name>)")
    from .argtypes import (add_cluster_options, add_figure_options, add_fmu_dir_option,
                           add_quiet_option, count)
    add_cluster_options(p)
    from ..sweep.spec import MAX_CASES
    p.add_argument("--max-cases", type=count, default=None,
                   help=f"refuse a spec of more cases than this (default {MAX_CASES:g}; "
                        "the same as --limit cases=N)")
    add_fmu_dir_option(p)
    from .vehicles import add_vehicle_option
    add_vehicle_option(p)
    add_figure_options(p)
    add_quiet_option(p)
    p.set_defaults(func=cmd_sweep)


SCHEDULER_SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


def check_scheduler_address(address):
    """Refuse a ``--scheduler`` that is not ``[scheme://]host:port`` of a scheme dask knows."""
    from ..sweep.spec import SweepError
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    host, _, port = rest.rpartition(":")
    if scheme not in SCHEDULER_SCHEMES or not rest or (
            scheme != "inproc" and (not host or not port.isdigit())):
        raise SweepError(f"--scheduler {address!r} is not a Dask scheduler address "
                         f"([{'|'.join(SCHEDULER_SCHEMES)}://]host:port, e.g. "
                         "tcp://10.0.0.5:8786)")


def cmd_sweep(args):
    from .argtypes import figure_options, progress_lines
    from ..sweep.client import run_sweep
    from ..sweep.spec import SweepError, load_spec
    if args.scheduler:
        check_scheduler_address(args.scheduler)  # before the spec's cases are validated
    from .vehicles import vehicle_argument
    spec = load_spec(args.spec, max_cases=args.max_cases, vehicle=vehicle_argument(args.vehicle))
    if args.scheduler and args.workers:
        raise SweepError("--workers applies to the local cluster only; with --scheduler the "
                         "cluster's workers are used")
    out = Path(args.out or f"results/sweep-{Path(args.spec).stem}")
    try:
        outcome = run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers,
                            fmu_dir=args.fmu_dir, progress=not args.quiet,
                            plots=figure_options(args), log_fn=progress_lines(args.quiet))
    except OSError as exc:  # e.g. a full disk while recording: every file written is complete
        raise SweepError(f"cannot write to sweep folder {str(out)!r}: {exc.strerror or exc}") from None
    totals = outcome["totals"]
    print(f"sweep {Path(args.spec).name}: {len(spec.cases)} cases "
          f"({', '.join(f'{v} {k}' for k, v in sorted(totals.items()))}); "
          f"{len(outcome['submitted'])} run now, {len(outcome['skipped'])} already finished")
    print(f"  table: {outcome['table']}")
    for path in outcome["plots"]:
        print(f"  plot:  {path}")
    return 0 if totals.get("finished", 0) == len(spec.cases) else 1
