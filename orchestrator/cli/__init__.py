"""The ``pneumaroll`` command line.

Every user error (bad argument, unknown scenario or parameter, malformed file, missing FMU)
ends with one line on stderr and exit code 2; ``--debug`` shows the traceback instead.
"""
from __future__ import annotations

import argparse
import logging
import os
import re
import signal
import sys
import threading

from pneumaroll.layout import LayoutError
from pneumaroll.parameters import ParameterError
from pneumaroll.errors import UserError

from .argtypes import (add_figure_options, add_fmu_dir_option, add_layout_option,
                       add_quiet_option, add_stop_time_option, figure_options, positive)

EXIT_USAGE = 2
EXIT_FAILED = 1


class CLIError(UserError):
    """A user-facing error: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        # A required option with a hidden alias (--layout) is a required group of one name.
        message = re.sub(r"^one of the arguments (\S+) is required$",
                         r"the following arguments are required: \1", message)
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
    from ..inputs.fmu_files import default_fmu_dir
    if args.layout:
        from pneumaroll.fmus.layout_fmu import build_layout_fmu, model_name
        from ..inputs.layout_files import resolve_layout
        layouts = [resolve_layout(spec) for spec in args.layout]  # all checked before a build
        for layout in layouts:
            path = build_layout_fmu(layout, args.out or default_fmu_dir())
            print(f"{model_name(layout)}: {path}")
        return 0
    for name, path in build_all(args.out or default_fmu_dir()).items():
        print(f"{name}: {path}")
    return 0


def cmd_scenarios(args):
    from ..inputs.scenarios import builtin_names, load
    for name in builtin_names():
        s = load(name)
        print(f"{name:16s} {s.kind:16s} {s.stop_time:5.1f} s  {s.description}")
    return 0


def _print_summary(summary):
    from ..report.summary import KEY_FIGURES
    keys = [f.name for f in KEY_FIGURES if f.printed]
    undetermined = summary.get("undetermined", {})
    for key in keys:
        if key in summary:
            value = summary[key]
            reason = undetermined.get(key, "")
            shown = (format(value, ".4g") if value is not None else
                     f"n/a ({reason[len('not applicable: '):]})" if reason.startswith("not applicable")
                     else f"undetermined: {reason}")
            print(f"  {key:45s} {shown}")
    for warning in summary.get("warnings", []):
        print(f"warning: {warning['message']}", file=sys.stderr)


def _record(args, scenario, label, run_kwargs, heading, runner=None):
    """Run under :func:`~.recording.record_run` with a progress bar; the options every run
    shares come from ``args``; prints ``heading`` and the summary when the run finished."""
    from ..studies.recording import record_run
    factory = _progress_factory(args.quiet)
    bar = factory(label, args.stop_time or scenario.stop_time) if factory else None
    run_kwargs = dict(run_kwargs, algorithm=args.algorithm, step=args.step,
                      stop_time=args.stop_time, output_interval=args.output_interval,
                      overrides=_parse_sets(args.set), extrapolation=args.extrapolation,
                      master_options=_master_options(args), exchange=args.exchange,
                      progress=bar.update_to if bar else None, debug_logging=args.debug)
    try:
        code, summary = record_run(
            scenario, args.out, run_kwargs, time_limit=args.time_limit, runner=runner,
            plots=figure_options(args),
            say=lambda line: (bar and bar.close(), print(line, file=sys.stderr)))
    finally:
        if bar:
            bar.close()
    if code == 0:
        print(f"{heading}: results in {args.out}/")
        _print_summary(summary)
    return code


def cmd_run(args):
    if args.scenario.endswith(".ssp"):
        return cmd_run_package(args)
    if args.layout is None:
        raise CLIError("pneumaroll run: --layout is required (oe, balanced or a layout file) unless the "
                       "scenario is an SSP package")
    from ..inputs.scenarios import load
    scenario = load(args.scenario)
    return _record(args, scenario, f"{scenario.name} {args.layout}",
                   dict(layout=args.layout, fmu_dir=args.fmu_dir,
                        truck_fmu=args.truck_fmu, pneumatics_fmu=args.pneumatics_fmu),
                   f"{scenario.name} / {args.layout} / {args.algorithm}")


def cmd_run_package(args):
    from ..ssp.execute import describe_package, run_package
    for option in ("layout", "truck_fmu", "pneumatics_fmu", "fmu_dir"):
        if getattr(args, option):
            raise CLIError(f"pneumaroll run: --{option.replace('_', '-')} does not apply to an SSP "
                           "package (its components are the FMUs)")
    scenario, layout = describe_package(args.scenario)
    return _record(args, scenario, f"{scenario.name} {layout}", {},
                   f"{args.scenario} ({scenario.name} / {layout} / {args.algorithm}, exchange "
                   f"{args.exchange})",
                   runner=lambda _scenario, **kwargs: run_package(args.scenario, **kwargs))


def cmd_export_ssp(args):
    from ..ssp.export import export_ssp
    out = export_ssp(args.scenario, args.layout, args.out, overrides=_parse_sets(args.set),
                     fmu_dir=args.fmu_dir, step=args.step)
    print(f"{out}: {args.scenario} with the {args.layout} layout as an SSP 1.0 package")
    return 0


def cmd_compare(args):
    from ..studies.recording import record_compare
    code, out = record_compare(args.scenarios, args.out, dict(
        algorithm=args.algorithm, step=args.step, output_interval=args.output_interval,
        overrides=_parse_sets(args.set), master_options=_master_options(args),
        fmu_dir=args.fmu_dir, progress_factory=_progress_factory(args.quiet),
        exchange=args.exchange, plots=figure_options(args), extrapolation=args.extrapolation,
        layouts=args.layouts.split(",") if args.layouts else None),
        time_limit=args.time_limit)
    print(f"report: {out['report']}")
    for note in out["notes"]:
        print(f"  {note}")
    contrasts = out.get("contrasts") or {}
    if set(contrasts) - {"balanced"}:
        for k, v in enumerate(next(iter(contrasts.values()))):
            print(f"  conclusion {v['number']}: " + "; ".join(
                f"{lay} vs OE {verdicts[k]['verdict']}" for lay, verdicts in contrasts.items()))
        return code
    for v in out["verdicts"]:
        print(f"  conclusion {v['number']}: {v['verdict']}")
    return code


def build_parser():
    from ..engine.masters import EXCHANGE_ORDERS
    from ..engine.adaptive import DEFAULT_TOLERANCE
    from ..engine.registry import ALGORITHMS, DEFAULT_ALGORITHM, DEFAULT_EXTRAPOLATION
    parser = _Parser(prog="pneumaroll", description="Truck air-suspension roll co-simulation (FMI 2.0, fmpy master).")
    parser.add_argument("--debug", action="store_true", help="show tracebacks and FMU debug logs")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("build-fmus", help="build the FMUs (truck, both pneumatic layouts, scenario player)")
    p.add_argument("--out", help="output folder (default: $PNEUMAROLL_FMU_DIR, else the per-user "
                   "cache that runs use)")
    p.add_argument("--layout", action="append", metavar="FILE",
                   help="build only the pneumatic FMU of this layout (a layout file or a "
                        "built-in name; repeatable)")
    p.set_defaults(func=cmd_build_fmus)

    p = sub.add_parser("scenarios", help="list the built-in scenarios")
    p.set_defaults(func=cmd_scenarios)

    def common(p):
        p.add_argument("--algorithm", default=DEFAULT_ALGORITHM, choices=list(ALGORITHMS),
                       help=f"master or reference (default {DEFAULT_ALGORITHM})")
        p.add_argument("--step", type=positive, help="communication step H [s], the largest one "
                       "for the adaptive master (default: the scenario's); must divide the stop time")
        p.add_argument("--output-interval", type=positive,
                       help="recorded sample spacing [s], a whole number of steps (default: the "
                            "scenario's, or the nearest finer one the step divides)")
        p.add_argument("--tolerance", type=positive,
                       help="tolerance of the adaptive master (default "
                            f"{DEFAULT_TOLERANCE:g}; see docs/performance.md)")
        p.add_argument("--set", action="append", metavar="NAME=VALUE",
                       help="parameter override by dotted name, e.g. truck.r_phi=1.2 (repeatable)")
        add_fmu_dir_option(p)
        add_quiet_option(p)
        p.add_argument("--time-limit", type=positive, metavar="SECONDS",
                       help="wall-clock limit; the run then ends with status timeout, exit 2")
        p.add_argument("--exchange", default="consistent", choices=list(EXCHANGE_ORDERS),
                       help="read the pneumatic forces after setting the new compressions "
                            "(consistent, default) or right after the step as generic masters "
                            "do (standard)")
        p.add_argument("--extrapolation", type=int, default=None, choices=(0, 1, 2),
                       help="input extrapolation order of the master (0 hold, 1 linear, 2 quadratic; "
                            f"default {DEFAULT_EXTRAPOLATION})")
        add_figure_options(p)

    p = sub.add_parser("run", help="run one scenario for one pneumatic layout")
    p.add_argument("scenario", help="built-in scenario name, scenario file (.toml) or SSP "
                                    "package (.ssp)")
    add_layout_option(p, help="pneumatic layout (required unless the scenario is an .ssp package)")
    add_stop_time_option(p)
    p.add_argument("--truck-fmu", help="use this truck FMU instead of the built one")
    p.add_argument("--pneumatics-fmu", help="use this pneumatic FMU instead of the built one")
    p.add_argument("--out", default="results/run", help="output folder (default results/run)")
    common(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("export-ssp", help="one scenario and layout as an SSP 1.0 package "
                                          "for other FMI tools")
    p.add_argument("scenario", help="built-in scenario name or scenario file (.toml)")
    add_layout_option(p, required=True)
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="parameter override by dotted name, written into the package's "
                        "parameter set (repeatable)")
    p.add_argument("--step", type=positive, default=1e-3,
                   help="the package's fixed communication step [s] for generic masters, which "
                        "hold their inputs (default 0.001)")
    add_fmu_dir_option(p)
    p.add_argument("--out", required=True, help="the .ssp file to write")
    p.set_defaults(func=cmd_export_ssp)

    p = sub.add_parser("compare", help="the layouts side by side, the paper's figures and conclusions")
    p.add_argument("scenarios", nargs="*", default=["cornering", "s-turn", "airspring-bench", "valve-bench"],
                   help="scenario names or files, or SSP packages (.ssp: one per layout)")
    p.add_argument("--out", default="results/compare", help="output folder (default results/compare)")
    p.add_argument("--layouts", metavar="LAYOUT,...",
                   help="comma-separated built-in names and layout files run on every scenario "
                        "and judged against OE (default: each scenario's layouts, oe and balanced)")
    common(p)
    p.set_defaults(func=cmd_compare)

    from .bench import register as register_bench
    from .convergence import register as register_convergence
    from .kernel import register as register_kernel
    from .layout import register as register_layout
    from .params import register as register_params
    from .sweep import register as register_sweep
    for register in (register_sweep, register_bench, register_convergence, register_params,
                     register_kernel, register_layout):
        register(sub)  # sub-commands defined in their modules
    for command in sub.choices.values():
        # Global options work after the subcommand too; SUPPRESS keeps the value given before it.
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                             help="show tracebacks and FMU debug logs")
    return parser


def _user_errors():
    from ..engine.fmu import FMUError
    from ..inputs.quantities import QuantityError
    from ..inputs.fmu_files import RunError
    from ..inputs.scenarios import ScenarioError
    from ..engine.masters import MasterError
    from ..records.outdir import OutputError
    from ..ssp import SspError
    from ..sweep import SweepError
    return (UserError, CLIError, ScenarioError, ParameterError, LayoutError, QuantityError, RunError,
            FMUError, MasterError, OutputError, SspError, SweepError)


def _interruptible():
    """Let SIGINT interrupt every subcommand, also in a process started with it ignored (a
    non-interactive shell starts its background jobs so; Python then leaves it ignored):
    ``pneumaroll run`` installs its own handler anyway, and a sweep, which stops on
    KeyboardInterrupt, would otherwise run on through Ctrl-C and ``kill -INT``."""
    if (threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is signal.SIG_IGN):
        signal.signal(signal.SIGINT, signal.default_int_handler)


def main(argv=None):
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    _interruptible()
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
    except BrokenPipeError:
        # The reader (``| head``) went away: stop quietly, and keep Python's final flush of
        # stdout from raising again at exit.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
