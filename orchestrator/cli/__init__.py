"""The ``pneumaroll`` command line.

Every user error (bad argument, unknown scenario or parameter, malformed file, missing FMU)
ends with one line on stderr and exit code 2; ``--debug`` shows the traceback instead.
"""
from __future__ import annotations

import argparse
import contextlib
import logging
import os
import re
import signal
import sys
import threading
import time

from pneumaroll.layout import LayoutError
from pneumaroll.naming import did_you_mean
from pneumaroll.parameters import ParameterError
from pneumaroll.errors import UserError

from .argtypes import CLIError
from .run_options import run_settings  # the settings of a run from its options
from ..engine.deadline import EXIT_SIGTERM, Terminated, handle_sigterm, invocation, process_start

EXIT_USAGE = 2
EXIT_FAILED = 1


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        # A required option with a hidden alias (--layout) is a required group of one name.
        message = re.sub(r"^one of the arguments (\S+) is required$",
                         r"the following arguments are required: \1", message)
        raise CLIError(f"{self.prog}: {message}{_choice_hint(message)}")

    def parse_args(self, args=None, namespace=None):
        """As argparse's, with the closest option suggested for an unrecognized one (Python
        3.11's argparse has no ``suggest_on_error``): ``--layuot`` -> ``--layout``."""
        _refuse_vehicle_option(self, sys.argv[1:] if args is None else list(args))
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            self.error(f"unrecognized arguments: {' '.join(extras)}"
                       f"{_option_hint(extras, self._command_parser(parsed))}")
        return parsed

    def _command_parser(self, parsed):
        """The sub-command's parser that read ``parsed`` (else this one)."""
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                return action.choices.get(getattr(parsed, action.dest, None), self)
        return self


def _refuse_vehicle_option(parser, args):
    """One line for ``--vehicle`` given to a sub-command that does not take it yet, before
    anything else of the command line is judged."""
    from .vehicles import VEHICLE_COMMANDS
    commands = next((a.choices for a in parser._actions
                     if isinstance(a, argparse._SubParsersAction)), {})
    command = next((a for a in args if a in commands), None)
    if (command is not None and command not in VEHICLE_COMMANDS
            and any(a.split("=", 1)[0] == "--vehicle" for a in args)):
        raise CLIError(f"pneumaroll {command}: --vehicle is not supported by {command} in this "
                       f"version (only by {', '.join(VEHICLE_COMMANDS)})")


def _option_hint(extras, parser):
    """``"; did you mean '--layout'?"`` for the first unrecognized option of ``extras``."""
    option = next((e.split("=", 1)[0] for e in extras if e.startswith("-")), None)
    if option is None:
        return ""
    names = [s for action in parser._actions for s in action.option_strings
             if action.help is not argparse.SUPPRESS]
    return did_you_mean(option, names)


def _choice_hint(message):
    """The closest choice to an invalid one in argparse's message (a mistyped sub-command)."""
    match = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)$", message)
    if not match:
        return ""
    return did_you_mean(match.group(1), re.findall(r"'([^']*)'", match.group(2)))


def build_parser():
    parser = _Parser(prog="pneumaroll", description="Truck air-suspension roll co-simulation (FMI 2.0, fmpy master).")
    parser.add_argument("--debug", action="store_true", help="show tracebacks and FMU debug logs")
    parser.add_argument("--limit", action="append", default=[], metavar="NAME=VALUE",
                        help="raise one of the bounds on sizes (docs/cli.md: the bounds table), "
                             "e.g. --limit dpi=2400; repeatable")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    from .build_fmus import register as register_build_fmus
    from .scenarios import register as register_scenarios
    from .run import register as register_run
    from .export_ssp import register as register_export_ssp
    from .compare import register as register_compare
    from .bench import register as register_bench
    from .convergence import register as register_convergence
    from .frequency_response import register as register_frequency_response
    from .kernel import register as register_kernel
    from .layout import register as register_layout
    from .params import register as register_params
    from .design import register as register_design
    from .sweep import register as register_sweep
    from .road import register as register_road
    from .vehicles import register as register_vehicles
    for register in (register_build_fmus, register_scenarios, register_run,
                     register_export_ssp, register_compare, register_sweep, register_design,
                     register_bench, register_convergence, register_params, register_kernel,
                     register_frequency_response, register_layout, register_road,
                     register_vehicles):
        register(sub)  # sub-commands defined in their modules
    for command in sub.choices.values():
        # Global options work after the subcommand too; SUPPRESS keeps the value given before it.
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                             help="show tracebacks and FMU debug logs")
        command.add_argument("--limit", action="append", default=argparse.SUPPRESS,
                             metavar="NAME=VALUE", help="raise a bound on sizes (docs/cli.md)")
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


@contextlib.contextmanager
def _quiet_build(quiet):
    """``--quiet``: no progress anywhere, the FMU build's lines included (warnings stay);
    the logger's level is restored afterwards (``main`` may be called again in-process)."""
    build_log = logging.getLogger("pneumaroll.build")
    previous = build_log.level
    if quiet:
        build_log.setLevel(logging.WARNING)
    try:
        yield
    finally:
        build_log.setLevel(previous)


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
    previous = handle_sigterm()  # SIGTERM unwinds like Ctrl-C (staging removed), exit 143
    # --time-limit counts from here: the process start for the command, the call from Python.
    start = process_start() if argv is None else time.monotonic()
    try:
        with invocation(start):
            return _main(argv)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _main(argv):
    debug = "--debug" in (sys.argv[1:] if argv is None else argv)
    errors = _user_errors()
    try:
        args = build_parser().parse_args(argv)
        if args.debug:
            logging.getLogger("pneumaroll").setLevel(logging.DEBUG)
        from pneumaroll.kernel_native import default_kernel
        default_kernel()  # a bad PNEUMAROLL_KERNEL: one line here, not inside every FMU
        from ..inputs.limits import overridden, parse_override
        with _quiet_build(getattr(args, "quiet", False) and not args.debug), \
                overridden(dict(parse_override(text) for text in args.limit)):
            return args.func(args)
    except errors as exc:
        if debug:
            raise
        print(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, file=sys.stderr)
        return EXIT_USAGE
    except Terminated:
        print("pneumaroll: terminated (SIGTERM)", file=sys.stderr)
        return EXIT_SIGTERM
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
