"""``pneumaroll convergence``: the options and the printing of
:func:`.studies.convergence.run_convergence`."""
from __future__ import annotations

import sys
from pathlib import Path

from ..records import storage
from ..studies.convergence import (CLOCKS, DEFAULT_CONFIGURATIONS, DEFAULT_STEPS,
                                   DEFAULT_TOLERANCES, ConvergenceError, format_table,
                                   run_convergence, work_precision_figure)
from .argtypes import (add_fmu_dir_option, add_layout_option, add_quiet_option,
                       add_stop_time_option, count)


def _float_list(text, allow_zero=False):
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConvergenceError(f"expected a comma-separated list of numbers, got {text!r}") \
            from None
    if not values or not all(v > 0 or (allow_zero and v == 0) for v in values):
        kind = "non-negative" if allow_zero else "positive"
        raise ConvergenceError(f"expected {kind} numbers, got {text!r}")
    return values


def cmd_convergence(args):
    log = (lambda m: print(f"  ... {m}", file=sys.stderr, flush=True)) if not args.quiet else None
    from ..records.outdir import OutputFolder
    with OutputFolder(args.out, "convergence") as folder:  # refused before any run
        res = run_convergence(
            args.scenario, args.layout,
            configurations=[c for c in args.masters.split(",") if c.strip()],
            steps=_float_list(args.steps), tolerances=_float_list(args.tolerances),
            max_substeps=_float_list(args.max_substeps) if args.max_substeps else (None,),
            substep_tolerances=(_float_list(args.substep_tolerances, allow_zero=True)
                                if args.substep_tolerances else (None,)),
            stop_time=args.stop_time, fmu_dir=args.fmu_dir, repeat=args.repeat, clock=args.clock,
            log=log)
        storage.write_json(folder.staging / "convergence.json", res)
        work_precision_figure(res, folder.staging / "work_precision.png")
        folder.commit()
    out = folder.target
    print(format_table(res))
    print(f"results in {out}/ (convergence.json, work_precision.png)")
    return 0


def register(subparsers):
    """Add the ``convergence`` subcommand to the ``pneumaroll`` command line."""
    p = subparsers.add_parser("convergence", help="error against wall time of each master "
                                                  "(work-precision diagram)")
    p.add_argument("scenario", help="vehicle scenario (built-in name or .toml file)")
    add_layout_option(p, required=True)
    p.add_argument("--masters", default=",".join(DEFAULT_CONFIGURATIONS),
                   help="comma-separated ALGORITHM:ORDER[:on|off] configurations (on/off: "
                        "input derivatives; default the masters' default) "
                        f"(default {','.join(DEFAULT_CONFIGURATIONS)})")
    p.add_argument("--steps", default=",".join(f"{H:g}" for H in DEFAULT_STEPS),
                   help="comma-separated communication steps H [s]")
    p.add_argument("--tolerances", default=",".join(f"{t:g}" for t in DEFAULT_TOLERANCES),
                   help="tolerances of the error-controlled masters")
    p.add_argument("--max-substeps", help="comma-separated values of the pneumatic FMU's "
                                          "max_substep [s] (default: the scenario's)")
    p.add_argument("--substep-tolerances",
                   help="comma-separated values of the pneumatic FMU's substep_tolerance "
                        "(0: fixed sub-steps; default: the FMU's)")
    add_stop_time_option(p)
    p.add_argument("--repeat", type=count, default=1, help="keep the fastest of N runs per point")
    p.add_argument("--clock", choices=list(CLOCKS), default="wall",
                   help="cost measure of the diagram and of the cheapest configurations: wall "
                        "time (default) or CPU time of this process (steadier on a busy machine)")
    add_fmu_dir_option(p)
    p.add_argument("--out", default="results/convergence", help="output folder")
    add_quiet_option(p, "lines")
    p.set_defaults(func=cmd_convergence)
