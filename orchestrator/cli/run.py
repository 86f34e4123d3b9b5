"""``pneumaroll run``: one scenario (or SSP package) for one layout, recorded by
:func:`~..studies.recording.record_run`, and its key figures printed."""
from __future__ import annotations

import sys

from .argtypes import CLIError, add_layout_option, add_stop_time_option
from .run_options import add_run_options, progress_factory, run_settings
from .vehicles import add_vehicle_option


def register(sub):
    """Add the ``run`` subcommand to the ``pneumaroll`` command line."""
    p = sub.add_parser("run", help="run one scenario for one pneumatic layout")
    p.add_argument("scenario", help="built-in scenario name, scenario file (.toml) or SSP "
                                    "package (.ssp)")
    add_layout_option(p, help="pneumatic layout (required unless the scenario is an .ssp package)")
    add_stop_time_option(p)
    p.add_argument("--truck-fmu", help="use this truck FMU instead of the built one")
    p.add_argument("--pneumatics-fmu", help="use this pneumatic FMU instead of the built one")
    p.add_argument("--out", default="results/run", help="output folder (default results/run)")
    add_run_options(p)
    add_vehicle_option(p)
    p.set_defaults(func=cmd_run)


def print_summary(summary):
    from ..report.summary import KEY_FIGURES
    keys = [f.name for f in KEY_FIGURES if f.printed]
    undetermined = summary.get("undetermined", {})
    for key in keys:
        if key in summary:
            value = summary[key]
            reason = undetermined.get(key, "")
            shown = (str(value).lower() if isinstance(value, bool) else
                     value if isinstance(value, str) else
                     format(value, ".4g") if value is not None else
                     f"n/a ({reason[len('not applicable: '):]})" if reason.startswith("not applicable")
                     else f"undetermined: {reason}")
            print(f"  {key:45s} {shown}")
    for message in dict.fromkeys(w["message"] for w in summary.get("warnings", [])):
        print(f"warning: {message}", file=sys.stderr)  # each once


def record(args, settings, label, heading, runner=None):
    """Run ``settings`` under :func:`~.recording.record_run` with a progress bar; prints
    ``heading`` and the summary when the run finished."""
    from ..studies.recording import record_run
    factory = progress_factory(args.quiet)
    scenario = settings.scenario
    bar = factory(label, settings.stop_time or scenario.stop_time) if factory else None
    try:
        code, summary = record_run(
            settings, runner=runner, progress=bar.update_to if bar else None,
            say=lambda line: (bar and bar.close(), print(line, file=sys.stderr)))
    finally:
        if bar:
            bar.close()
    if summary["status"] == "finished":
        print(f"{heading}: results in {args.out}/")
        print_summary(summary)
    else:  # a failed run's warnings say what went wrong before it failed: show them too
        for warning in summary.get("warnings", []):
            print(f"warning: {warning['message']}", file=sys.stderr)
    return code


def cmd_run(args):
    if args.scenario.endswith(".ssp"):
        return cmd_run_package(args)
    if args.layout is None and not _vehicle_layout(args.vehicle):
        raise CLIError("pneumaroll run: --layout is required (oe, balanced or a layout file) unless the "
                       "scenario is an SSP package or the vehicle file names its tractor's layout")
    from ..inputs.scenarios import load
    scenario = load(args.scenario)
    settings = run_settings(args, scenario=scenario, layout=args.layout,
                            truck_fmu=args.truck_fmu, pneumatics_fmu=args.pneumatics_fmu,
                            debug_logging=args.debug, vehicle=args.vehicle)
    layout = args.layout or _vehicle_layout(args.vehicle)
    return record(args, settings, f"{scenario.name} {layout}",
                   f"{scenario.name} / {layout} / {args.algorithm}")


def _vehicle_layout(vehicle):
    """The layout a vehicle file gives its tractor, or None."""
    if vehicle is None:
        return None
    from ..inputs.vehicles import load_vehicle
    return load_vehicle(vehicle).tractor.layout


def cmd_run_package(args):
    from ..ssp.execute import describe_package, run_package_with
    for option in ("layout", "truck_fmu", "pneumatics_fmu", "fmu_dir", "vehicle"):
        if getattr(args, option):
            raise CLIError(f"pneumaroll run: --{option.replace('_', '-')} does not apply to an SSP "
                           "package (its components are the FMUs)")
    scenario, layout = describe_package(args.scenario)
    return record(args, run_settings(args, scenario=scenario, debug_logging=args.debug),
                   f"{scenario.name} {layout}",
                   f"{args.scenario} ({scenario.name} / {layout} / {args.algorithm}, exchange "
                   f"{args.exchange})",
                   runner=lambda settings, **live: run_package_with(args.scenario, settings,
                                                                    **live))
