"""The ``pneumaroll`` command line.

Every user error (bad argument, unknown scenario or parameter, malformed file, missing FMU)
ends with one line on stderr and exit code 2; ``--debug`` shows the traceback instead.
"""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from pneumaroll.layout import LayoutError
from pneumaroll.parameters import ParameterError
from pneumaroll.errors import UserError

from .arguments import positive

EXIT_USAGE = 2
EXIT_FAILED = 1


class CLIError(UserError):
    """A user-facing error: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise CLIError(f"{self.prog}: {message}")


def _progress_factory(quiet):
    """A tqdm bar per run, updated with simulated time."""
    if quiet:
        return None
    from tqdm import tqdm

    class Bar(tqdm):
        def update_to(self, t):
            self.update(max(0.0, t - self.n))

    def make(label, total):
        return Bar(total=total, desc=label, unit="sim s", leave=False, mininterval=0.5,
                   delay=1.0, bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]")
    return make


def _parse_sets(items):
    out = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise CLIError(f"--set expects NAME=VALUE, got {item!r}")
        value = value.strip()
        try:
            out[name.strip()] = float(value)
        except ValueError:
            out[name.strip()] = value
    return out


def _master_options(args):
    return {} if args.tolerance is None else {"tolerance": args.tolerance}


# ---------------------------------------------------------------------------- commands
def cmd_build_fmus(args):
    from pneumaroll.fmus.build import build_all
    for name, path in build_all(args.out).items():
        print(f"{name}: {path}")
    return 0


def cmd_scenarios(args):
    from .scenarios import builtin_names, load
    for name in builtin_names():
        s = load(name)
        print(f"{name:16s} {s.kind:16s} {s.stop_time:5.1f} s  {s.description}")
    return 0


def _print_summary(summary):
    keys = ("peak_roll_deg", "roll_settling_time_s", "peak_pitch_deg",
            "peak_side_to_side_pressure_difference_psi", "peak_front_rear_pressure_difference_psi",
            "peak_deflection_in", "air_used_kg", "energy_residual_J")
    for key in keys:
        if key in summary:
            value = summary[key]
            print(f"  {key:45s} {'never' if value is None else format(value, '.4g')}")


def cmd_run(args):
    from .output import write_run
    from .run import run
    from .scenarios import load
    scenario = load(args.scenario)
    factory = _progress_factory(args.quiet)
    bar = factory(f"{scenario.name} {args.suspension}", args.stop_time or scenario.stop_time) if factory else None
    try:
        result = run(scenario, args.suspension, algorithm=args.algorithm, step=args.step,
                     stop_time=args.stop_time, overrides=_parse_sets(args.set),
                     extrapolation=args.extrapolation, fmu_dir=args.fmu_dir,
                     truck_fmu=args.truck_fmu, pneumatics_fmu=args.pneumatics_fmu,
                     progress=bar.update_to if bar else None, debug_logging=args.debug,
                     master_options=_master_options(args))
    finally:
        if bar:
            bar.close()
    summary = write_run(result, args.out, scenario.settle_from)
    if not result.success:
        print(f"pneumaroll run: {result.message}", file=sys.stderr)
        print(f"partial result: {Path(args.out) / 'result.partial.csv'}", file=sys.stderr)
        return EXIT_FAILED
    print(f"{scenario.name} / {args.suspension} / {args.algorithm}: results in {args.out}/")
    _print_summary(summary)
    return 0


def cmd_compare(args):
    from .compare import compare
    out = compare(args.scenarios, args.out, algorithm=args.algorithm, step=args.step,
                  master_options=_master_options(args),
                  overrides=_parse_sets(args.set), fmu_dir=args.fmu_dir,
                  progress_factory=_progress_factory(args.quiet),
                  log=lambda m: print(m, file=sys.stderr))
    print(f"report: {out['report']}")
    for v in out["verdicts"]:
        print(f"  conclusion {v['number']}: {v['verdict']}")
    failed = [f"{s}/{l}" for s, d in out["summaries"].items() for l, v in d.items() if v["status"] != "finished"]
    return EXIT_FAILED if failed else 0


def build_parser():
    from .run import SUSPENSIONS
    from .adaptive import DEFAULT_TOLERANCE
    from .runners import ALGORITHMS, DEFAULT_ALGORITHM, DEFAULT_EXTRAPOLATION
    parser = _Parser(prog="pneumaroll", description="Truck air-suspension roll co-simulation (FMI 2.0, fmpy master).")
    parser.add_argument("--debug", action="store_true", help="show tracebacks and FMU debug logs")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("build-fmus", help="build the three FMUs")
    p.add_argument("--out", default="build/fmus", help="output folder (default build/fmus)")
    p.set_defaults(func=cmd_build_fmus)

    p = sub.add_parser("scenarios", help="list the built-in scenarios")
    p.set_defaults(func=cmd_scenarios)

    def common(p):
        p.add_argument("--algorithm", default=DEFAULT_ALGORITHM, choices=list(ALGORITHMS),
                       help=f"master or reference (default {DEFAULT_ALGORITHM})")
        p.add_argument("--step", type=positive, help="communication step H [s], the largest one "
                       "for the adaptive master (default: the scenario's)")
        p.add_argument("--tolerance", type=positive,
                       help="tolerance of the adaptive master (default "
                            f"{DEFAULT_TOLERANCE:g}; see docs/performance.md)")
        p.add_argument("--set", action="append", metavar="NAME=VALUE",
                       help="parameter override by dotted name, e.g. truck.r_phi=1.2 (repeatable)")
        p.add_argument("--fmu-dir", help="folder of the built FMUs (default build/fmus)")
        p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = sub.add_parser("run", help="run one scenario for one suspension")
    p.add_argument("scenario", help="built-in scenario name or scenario file (.toml)")
    p.add_argument("--suspension", required=True, choices=list(SUSPENSIONS))
    p.add_argument("--stop-time", type=positive)
    p.add_argument("--extrapolation", type=int, default=DEFAULT_EXTRAPOLATION, choices=(0, 1, 2),
                   help="input extrapolation order of the master (0 hold, 1 linear, 2 quadratic; "
                        f"default {DEFAULT_EXTRAPOLATION})")
    p.add_argument("--truck-fmu", help="use this truck FMU instead of the built one")
    p.add_argument("--pneumatics-fmu", help="use this pneumatic FMU instead of the built one")
    p.add_argument("--out", default="results/run", help="output folder (default results/run)")
    common(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("compare", help="both layouts, the paper's figures and conclusions")
    p.add_argument("scenarios", nargs="*", default=["cornering", "s-turn", "airspring-bench", "valve-bench"])
    p.add_argument("--out", default="results/compare", help="output folder (default results/compare)")
    common(p)
    p.set_defaults(func=cmd_compare)

    for name, module in (("sweep", "sweep"), ("bench", "bench"), ("convergence", "convergence")):
        try:
            mod = __import__(f"pneumaroll.orchestrator.{module}", fromlist=["register"])
        except ImportError:
            continue
        mod.register(sub)
    return parser


def _user_errors():
    from .fmu import FMUError
    from .quantities import QuantityError
    from .run import RunError
    from .scenarios import ScenarioError
    from .masters import MasterError
    try:
        from .sweep import SweepError
        extra = (SweepError,)
    except ImportError:
        extra = ()
    return (UserError, CLIError, ScenarioError, ParameterError, LayoutError, QuantityError,
            RunError, FMUError, MasterError) + extra


def main(argv=None):
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    debug = "--debug" in (sys.argv[1:] if argv is None else argv)
    errors = _user_errors()
    try:
        args = build_parser().parse_args(argv)
        if args.debug:
            logging.getLogger("pneumaroll").setLevel(logging.DEBUG)
        return args.func(args)
    except errors as exc:
        if debug:
            raise
        print(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("pneumaroll: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
