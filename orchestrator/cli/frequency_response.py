"""The ``pneumaroll frequency-response`` sub-command: argparse over
:mod:`..studies.frequency_response` (sine dwells on Dask, the CSV and the Bode figure)."""
from __future__ import annotations

import math
from pathlib import Path

from pneumaroll.constants import G

from ..studies.frequency_response import (DEFAULT_FREQUENCIES, LONGEST_DWELL,
                                          FrequencyResponseError, _overrides, bode_figure,
                                          crossover, parse_frequencies, study, write_csv)


def register(sub):
    """Add ``frequency-response`` to the CLI's sub-parsers."""
    from .argtypes import add_figure_options, add_fmu_dir_option, add_quiet_option, count
    from ..inputs.layout_names import LAYOUTS
    p = sub.add_parser("frequency-response", help="sine-dwell roll response against frequency (Dask)",
                       description="Sine-dwell frequency response of roll, pitch and the drive-axle "
                                   "deflections: each frequency run until periodic, on a Dask cluster.")
    p.add_argument("--layout", choices=LAYOUTS + ("both",), default="both",
                   help="pneumatic layout (default both: the Bode figure compares them)")
    p.add_argument("--amplitude", default="0.15 g",
                   help="amplitude of a_y, with a unit (default 0.15 g)")
    p.add_argument("--frequencies", default=",".join(f"{f:g}" for f in DEFAULT_FREQUENCIES),
                   help="dwell frequencies in Hz, comma separated (default %(default)s)")
    p.add_argument("--out", help="output folder (default results/frequency-response)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="parameter override by dotted name (repeatable)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address (default: a local cluster)")
    p.add_argument("--workers", type=count, help="worker processes of the local cluster (default: CPUs)")
    add_fmu_dir_option(p)
    add_figure_options(p)
    add_quiet_option(p, progress="lines")
    p.set_defaults(func=cmd_frequency_response)


def cmd_frequency_response(args):
    from .argtypes import figure_options, progress_lines
    from ..inputs.quantities import quantity
    from ..sweep.client import quiet_workers, start_client
    amplitude = quantity(args.amplitude, "--amplitude", "m/s2")
    if not (math.isfinite(amplitude) and 0 < amplitude <= 2 * G):
        raise FrequencyResponseError(f"--amplitude must lie in (0, 2 g], got {args.amplitude!r}")
    frequencies = parse_frequencies(args.frequencies)
    figure_options(args)  # a bad --dpi refused before any dwell runs
    layouts = ("oe", "balanced") if args.layout == "both" else (args.layout,)
    overrides = _overrides(args.set)
    out = Path(args.out or "results/frequency-response")
    say = progress_lines(args.quiet)
    from ..inputs.fmu_files import fmu_path
    from ..records.outdir import OutputFolder
    for kind in ("truck",) + layouts:
        fmu_path(kind, args.fmu_dir)  # built once here, not by every worker at once
    options = figure_options(args)
    with OutputFolder(out, "frequency-response") as folder:  # refused before any dwell
        client, cluster = start_client(args.scheduler, args.workers, len(layouts) * len(frequencies))
        if args.quiet:
            quiet_workers(client)
        try:
            rows = study(layouts, frequencies, amplitude, overrides, args.fmu_dir, client,
                         progress=lambda done, total: say(f"frequency-response: {done}/{total} dwells"))
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
        write_csv(folder.staging / "frequency_response.csv", rows)
        figure = bode_figure(rows, options.path(folder.staging, "bode"), options, amplitude) \
            if options else None
        folder.commit()
    print(f"frequency-response: {len(rows)} dwells; table: {folder.target / 'frequency_response.csv'}")
    if figure is not None:
        print(f"  figure: {folder.target / Path(figure).name}")
    if len(layouts) == 2:
        f = crossover(rows)
        print("  roll: balanced rolls less at every frequency" if f is None else
              f"  roll: balanced rolls more than OE from {f:.3g} Hz up")
    not_periodic = [f"{r['layout']} {r['frequency_hz']:g} Hz" for r in rows if not r["periodic"]]
    if not_periodic:
        print(f"  not periodic within {LONGEST_DWELL:g} s: {', '.join(not_periodic)}")
    return 0 if not not_periodic else 1
