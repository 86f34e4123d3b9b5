"""The options every run shares (``pneumaroll run``, ``pneumaroll compare``) and the
:class:`~..engine.settings.RunSettings` they give."""
from __future__ import annotations

from .argtypes import (CLIError, add_figure_options, add_fmi_version_option, add_fmu_dir_option, add_quiet_option,
                       figure_options, positive)


def add_run_options(p):
    """The options every run shares (``run``, ``compare``): master, step, output grid,
    overrides, FMUs, progress, time limit, exchange, extrapolation, figures."""
    from ..engine.masters import DEFAULT_INPUT_DERIVATIVES, EXCHANGE_ORDERS
    from ..engine.adaptive import DEFAULT_TOLERANCE
    from ..engine.registry import ALGORITHMS, DEFAULT_ALGORITHM, DEFAULT_EXTRAPOLATION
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
    add_fmi_version_option(p, "run the FMI 2.0 FMUs (2, default) or the FMI 3.0 ones (3, "
                           "<model>_fmi3.fmu); FMUs given by file run as their version says")
    add_quiet_option(p)
    p.add_argument("--time-limit", type=positive, metavar="SECONDS",
                   help="wall-clock limit of the whole invocation (from the process start); "
                        "the run then ends with status timeout, exit 2")
    p.add_argument("--exchange", default="consistent", choices=list(EXCHANGE_ORDERS),
                   help="read the pneumatic forces after setting the new compressions "
                        "(consistent, default) or right after the step as generic masters "
                        "do (standard)")
    p.add_argument("--extrapolation", type=int, default=None, choices=(0, 1, 2),
                   help="input extrapolation order of the master (0 hold, 1 linear, 2 quadratic; "
                        f"default {DEFAULT_EXTRAPOLATION})")
    p.add_argument("--input-derivatives", default=None, choices=("on", "off"),
                   help="give FMUs that take input derivatives (canInterpolateInputs) the "
                        "extrapolation polynomials instead of their step means: third-order "
                        f"coupling (default {'on' if DEFAULT_INPUT_DERIVATIVES else 'off'}; "
                        "see docs/performance.md)")
    add_figure_options(p)


def run_settings(args, **fields):
    """The :class:`~..engine.settings.RunSettings` the options every run shares give
    (``run``, ``compare``), with ``fields`` (the scenario, layout, FMUs ...)."""
    from ..engine.settings import RunSettings
    return RunSettings(algorithm=args.algorithm, master_options=master_options_of(args),
                       step=args.step, stop_time=getattr(args, "stop_time", None),
                       output_interval=args.output_interval, extrapolation=args.extrapolation,
                       exchange=args.exchange, overrides=parse_sets(args.set),
                       input_derivatives=(None if args.input_derivatives is None
                                          else args.input_derivatives == "on"),
                       fmu_dir=args.fmu_dir, fmi_version=args.fmi_version,
                       time_limit=args.time_limit, out=args.out,
                       plots=figure_options(args), **fields)


def parse_sets(items):
    """``--set NAME=VALUE`` items as ``{name: float or text}``."""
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


def master_options_of(args):
    """The master's own options the arguments give (``--tolerance``)."""
    return {} if args.tolerance is None else {"tolerance": args.tolerance}


def progress_factory(quiet):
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
