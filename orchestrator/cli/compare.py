"""``pneumaroll compare``: both layouts on each scenario, through
:func:`~..studies.recording.record_compare`; prints where the report is, the key figures and
the verdicts."""
from __future__ import annotations

from .run_options import add_run_options, progress_factory, run_settings
from .vehicles import add_vehicle_option


def register(sub):
    """Add the ``compare`` subcommand to the ``pneumaroll`` command line."""
    p = sub.add_parser("compare", help="the layouts side by side, the paper's figures and conclusions")
    p.add_argument("scenarios", nargs="*", default=["cornering", "s-turn", "airspring-bench", "valve-bench"],
                   help="scenario names or files, or SSP packages (.ssp: one per layout)")
    p.add_argument("--out", default="results/compare", help="output folder (default results/compare)")
    p.add_argument("--layouts", metavar="LAYOUT,...",
                   help="comma-separated built-in names and layout files run on every scenario "
                        "and judged against OE (default: each scenario's layouts, oe and balanced)")
    add_run_options(p)
    add_vehicle_option(p)
    p.set_defaults(func=cmd_compare)


def cmd_compare(args):
    from ..studies.recording import record_compare
    code, out = record_compare(args.scenarios, run_settings(args, vehicle=args.vehicle),
                               progress_factory=progress_factory(args.quiet),
                               layouts=args.layouts.split(",") if args.layouts else None)
    print(f"report: {out['report']}")
    for note in out["notes"]:
        print(f"  {note}")
    if out.get("key_figures"):
        print("key figures (display units; the table in key_figures.md):")
        print("".join(f"  {line}\n" for line in out["key_figures"].splitlines()), end="")
    contrasts = out.get("contrasts") or {}
    if set(contrasts) - {"balanced"}:  # several layouts, each judged against OE
        for k, v in enumerate(next(iter(contrasts.values()))):
            print(f"  conclusion {v['number']}: " + "; ".join(
                f"{lay} vs OE {verdicts[k]['verdict']}" for lay, verdicts in contrasts.items()))
        return code
    for v in out["verdicts"]:
        print(f"  conclusion {v['number']}: {v['verdict']}")
    return code
