"""The ``pneumaroll optimize`` and ``pneumaroll sensitivity`` sub-commands."""
from __future__ import annotations

from pathlib import Path


def register(sub):
    """Add ``optimize`` and ``sensitivity`` to the CLI's sub-parsers."""
    from .argtypes import add_cluster_options, add_figure_options, add_fmu_dir_option, add_quiet_option
    from .vehicles import add_vehicle_option
    for name, help_, description in (
            ("optimize", "Pareto front of key figures (NSGA-II on Dask, resumable)",
             "Search the spec's design space for the Pareto front of its objectives; running the "
             "same command again continues an interrupted study from its stored evaluations."),
            ("sensitivity", "Sobol or Morris sensitivity of key figures (on Dask, resumable)",
             "Rank the spec's parameters by their influence on key figures; running the same "
             "command again runs only the samples not yet stored.")):
        p = sub.add_parser(name, help=help_, description=description)
        p.add_argument("spec", help="study spec (.toml)")
        p.add_argument("--out", help=f"output folder (default results/{name}-<spec name>)")
        add_cluster_options(p)
        add_fmu_dir_option(p)
        add_vehicle_option(p)
        add_figure_options(p)
        add_quiet_option(p)
        p.set_defaults(func=cmd_study, study=name)


def cmd_study(args):
    from .argtypes import figure_options, progress_lines
    from ..design.spec import DesignError, load_spec, require_optimize, require_sensitivity
    from .vehicles import vehicle_argument
    spec = load_spec(args.spec, vehicle=vehicle_argument(args.vehicle))
    (require_optimize if args.study == "optimize" else require_sensitivity)(spec)
    if args.scheduler and args.workers:
        raise DesignError("--workers applies to the local cluster only; with --scheduler the "
                          "cluster's workers are used")
    out = Path(args.out or f"results/{args.study}-{Path(args.spec).stem}")
    if args.study == "optimize":
        from ..design.optimize import run_optimize as run
    else:
        from ..design.sensitivity import run_sensitivity as run
    try:
        outcome = run(spec, out, scheduler=args.scheduler, workers=args.workers,
                      fmu_dir=args.fmu_dir, progress=not args.quiet, plots=figure_options(args),
                      say=progress_lines(args.quiet))
    except OSError as exc:  # e.g. a full disk: every file written is complete
        raise DesignError(f"cannot write to study folder {str(out)!r}: {exc.strerror or exc}") from None
    print(f"{args.study} {Path(args.spec).name}: {outcome['evaluations']} designs, "
          f"{outcome['ran']} runs now, {outcome['served']} served from the store")
    if args.study == "optimize":
        print(f"  front: {outcome['pareto']} ({len(outcome['front'])} designs)")
    else:
        print(f"  indices: {outcome['table']}")
    print(f"  report: {outcome['report']}")
    for path in outcome["plots"]:
        print(f"  plot:   {path}")
    return 0
