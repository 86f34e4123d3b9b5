"""``pneumaroll road --class C --length "2 km" --seed 1 --out road.csv``: write a seeded ISO
8608 road profile (:mod:`pneumaroll.road`) as CSV (``x``, ``z_left``, ``z_right`` in metres)."""
from __future__ import annotations

MAX_LENGTH = 1e5
"""The longest road written [m] (100 km: 2 million rows at 5 cm)."""


def register(sub):
    p = sub.add_parser("road", help="write a random ISO 8608 road profile (CSV)")
    p.add_argument("--class", dest="road_class", required=True,
                   help="ISO 8608 road class, A (smoothest) to H")
    p.add_argument("--length", required=True, help='length of the road (e.g. "2 km", or metres)')
    p.add_argument("--seed", type=int, default=0, help="random seed (the same seed, the same road)")
    p.add_argument("--dx", default="0.05 m", help="sample spacing (default 0.05 m)")
    p.add_argument("--out", required=True, help="the CSV file to write")
    p.set_defaults(func=cmd_road)


def cmd_road(args):
    from pneumaroll import road
    from ..inputs.quantities import quantity
    from ..inputs.roads import profile_text
    from ..records.outdir import file_stamp, output_file
    from ..records.storage import write_text
    from .argtypes import CLIError

    length = quantity(args.length, "--length", "m")
    dx = quantity(args.dx, "--dx", "m")
    if not 0 < length <= MAX_LENGTH:
        raise CLIError(f"--length must be > 0 and at most {MAX_LENGTH / 1000:g} km, got {length:g} m")
    if args.seed < 0:
        raise CLIError(f"--seed must be >= 0, got {args.seed}")
    road_class = road.class_value(args.road_class) and args.road_class.strip().upper()
    profile = road.generate(road_class, length, args.seed, dx=dx)  # before the file is touched
    comments = (file_stamp("road"),
                f"ISO 8608 class {road_class} (Gd(n0) = {road.ROAD_CLASSES[road_class]:.4g} m^3, "
                f"n0 = {road.N0:g} cycles/m, waviness {road.WAVINESS:g}), seed {args.seed}, "
                f"dx {dx:g} m; tracks {road.DEFAULT_TRACK:g} m apart")
    with output_file(args.out) as path:  # a new file, or a road pneumaroll wrote
        write_text(path, profile_text(profile, comments))
    print(f"road: {profile.length:.1f} m of class {road_class}, "
          f"RMS height {float(profile.z_left.std()) * 1000:.2f} mm (left) -> {path}")
    return 0
