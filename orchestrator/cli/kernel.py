"""``pneumaroll kernel LAYOUT``: print the generated kernel module of a layout.

The pneumatic FMUs run kernels generated from the layout's plan (:mod:`pneumaroll.kernel`);
this shows their source, exactly as an FMU of that layout carries it.
"""
from __future__ import annotations


def register(sub):
    p = sub.add_parser("kernel", help="print the generated kernel source of a layout")
    p.add_argument("layout", help="built-in layout name (oe, balanced, closed) or a layout file")
    p.add_argument("--valve-lag", action="store_true",
                   help="the variant with a valve spool lag (tau_valve > 0)")
    p.add_argument("--transport-delay", action="store_true",
                   help="the variant with hose transport delays")
    p.set_defaults(func=cmd_kernel)


def cmd_kernel(args):
    from pneumaroll.kernel import module_text
    from pneumaroll.layout import get_layout
    from pneumaroll.plan import NetworkPlan
    from ..inputs.layout_files import is_layout_file, resolve_layout

    layout = (get_layout(args.layout) if args.layout == "closed" and not is_layout_file(args.layout)
              else resolve_layout(args.layout))
    plan = NetworkPlan.from_layout(layout, has_lag=args.valve_lag,
                                   transport_delay=args.transport_delay)
    print(module_text(plan), end="")
    return 0
