"""A scenario's road (``road = { class = "C", speed = "80 km/h", seed = 1 }`` or
``road = { file = "road.csv", speed = "80 km/h" }``) and road profile files.

A road becomes the six road-height inputs ``z_r_fl .. z_r_rr`` of the truck, each a ``table``
signal over time (:func:`pneumaroll.road.corner_tables`), so the scenario FMU, the SSP export
and every master play it as any other table.  The axles' delays come from the truck geometry
of the scenario (the defaults with the scenario's ``[parameters]``).

A profile file is CSV: a header ``x,z_left,z_right`` (metres), then rows of numbers; lines
starting with ``#`` are comments (``pneumaroll road`` writes its stamp and the road's
description there).
"""
from __future__ import annotations

import io
import math

import numpy as np

from pneumaroll import road, signals
from pneumaroll.errors import UserError
from pneumaroll.parameters import TruckParams

from .quantities import quantity
from .tomlfile import read_limited

PROFILE_COLUMNS = ("x", "z_left", "z_right")
MAX_PROFILE_BYTES = 64 << 20
"""A profile file larger than this (64 MiB) is refused unread."""
ROAD_KEYS = {"class", "speed", "seed", "file", "dx", "lead_in"}
LEAD_IN = 20.0
"""Default distance [m] over which a road rises from zero ahead of the front axle
(:func:`road.lead_in`; ``lead_in = 0`` plays a profile as it is): the truck starts at rest on a
level road."""


class RoadFileError(UserError):
    """A road profile file that cannot be read."""


def read_profile(path):
    """The :class:`~pneumaroll.road.RoadProfile` of a CSV file (columns ``x``, ``z_left``,
    ``z_right`` in metres), refused in one line naming the file and the problem."""
    raw = read_limited(path, RoadFileError, "road profile", MAX_PROFILE_BYTES)
    try:
        lines = [line for line in raw.decode("utf-8").splitlines()
                 if line.strip() and not line.lstrip().startswith("#")]
    except UnicodeDecodeError:
        raise RoadFileError(f"{path}: a road profile is UTF-8 text (CSV)") from None
    if not lines:
        raise RoadFileError(f"{path}: empty road profile (header x,z_left,z_right, then rows)")
    names = tuple(n.strip().strip('"') for n in lines[0].split(","))
    if names != PROFILE_COLUMNS:
        raise RoadFileError(f"{path}: the header must be {','.join(PROFILE_COLUMNS)} "
                            f"(metres), got {lines[0][:80]!r}")
    try:
        rows = np.loadtxt(io.StringIO("\n".join(lines[1:])), delimiter=",", ndmin=2, dtype=float)
    except ValueError as exc:
        raise RoadFileError(f"{path}: cannot read the rows: {str(exc).splitlines()[0]}") from None
    if rows.shape[1:] != (3,):
        raise RoadFileError(f"{path}: every row needs three numbers (x, z_left, z_right)")
    if np.any(np.abs(rows[:, 1:]) > 0.5):
        raise RoadFileError(f"{path}: a road height beyond 0.5 m (heights are in metres)")
    try:
        return road.RoadProfile(rows[:, 0], rows[:, 1], rows[:, 2])
    except road.RoadError as exc:
        raise RoadFileError(f"{path}: {exc}") from None


def profile_text(profile, comments=()):
    """The CSV text of a profile (:func:`read_profile` reads it back), ``comments`` as ``#``
    lines first; heights to the micrometre's thousandth."""
    out = io.StringIO()
    for line in comments:
        out.write(f"# {line}\n")
    out.write(",".join(PROFILE_COLUMNS) + "\n")
    np.savetxt(out, np.column_stack([profile.x, profile.z_left, profile.z_right]),
               delimiter=",", fmt=("%.6f", "%.9e", "%.9e"))
    return out.getvalue()


def scenario_road(spec, stop_time, parameters, base_dir, error):
    """The road inputs ``{"z_r_fl": Table, ...}`` of a scenario's ``road`` table; ``error``
    the scenario's error class (one line)."""
    if not isinstance(spec, dict):
        raise error(f"road must be a table, e.g. road = {{ class = \"C\", speed = \"80 km/h\", "
                    f"seed = 1 }}, got {spec!r:.40}")
    unknown = sorted(set(spec) - ROAD_KEYS)
    if unknown:
        raise error(f"road: unknown key {unknown[0]!r} (keys: {', '.join(sorted(ROAD_KEYS))})")
    if ("class" in spec) == ("file" in spec):
        raise error("road: give either class (ISO 8608, A-H) or file (a profile CSV), not both")
    if "speed" not in spec:
        raise error("road: speed is required (e.g. speed = \"80 km/h\")")
    speed = quantity(spec["speed"], "road.speed", "m/s")
    if not (math.isfinite(speed) and 0 < speed <= 70):
        raise error(f"road.speed must be > 0 and at most 70 m/s (252 km/h), got {speed:g} m/s")
    truck = _truck_geometry(parameters)
    lead = quantity(spec.get("lead_in", LEAD_IN), "road.lead_in", "m")
    if not (math.isfinite(lead) and 0 <= lead <= 1000):
        raise error(f"road.lead_in must be 0 to 1000 m, got {lead:g} m")
    try:
        if "file" in spec:
            if not isinstance(spec["file"], str):
                raise error(f"road.file must be a file name, got {spec['file']!r:.40}")
            profile = read_profile((base_dir / spec["file"]).resolve())
        else:
            seed = spec.get("seed", 0)
            if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
                raise error(f"road.seed must be a whole number >= 0, got {seed!r:.40}")
            dx = quantity(spec.get("dx", road.DEFAULT_DX), "road.dx", "m")
            length = max(road.axle_offsets(truck)) + speed * stop_time + 2 * dx
            profile = road.generate(spec["class"], length, seed, dx=dx)
        start = max(road.axle_offsets(truck))  # where the front axle stands at t = 0
        tables = road.corner_tables(road.lead_in(profile, lead, start), speed, truck, stop_time)
    except (road.RoadError, RoadFileError) as exc:
        raise error(f"road: {exc}") from None
    return {f"z_r_{c}": signals.Table(tuple(t), tuple(z)) for c, (t, z) in tables.items()}


def _truck_geometry(parameters):
    """The truck parameters the axles' delays read: defaults with the scenario's numeric
    ``truck.a``, ``truck.b1``, ``truck.b2`` overrides."""
    changes = {}
    for name in ("a", "b1", "b2"):
        value = parameters.get(f"truck.{name}")
        if value is not None:
            changes[name] = quantity(value, f"parameters.truck.{name}", "m")
    return TruckParams().replace(**changes) if changes else TruckParams()
