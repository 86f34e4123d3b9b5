"""The extremes of a few outputs over every communication step, for the validity checks.

A run records its outputs on the output grid (every 10 ms, say), but a tire can lift off and
land again between two samples: the validity checks (:mod:`.validity`) would miss it.  A
:class:`StepExtremes` observer is handed to the master, which calls :meth:`observe` after
every accepted communication step; it reads the outputs the checks look at (compressions, tire
loads, airspring pressures: fourteen numbers, two FMI calls) and keeps, for each, the state of
all of them at the step where that one was lowest and where it was highest.  These few real
states (at most two per output) are merged into the recorded samples before the checks run, so
a limit crossed at any step is reported, with the worst value and its time.

The hook in the master is one line per stepping loop (``for observer in self.observers:
observer.observe(self, t)``); the observer reads the FMUs through the master's system and
keeps everything else to itself.
"""
from __future__ import annotations

from operator import gt, lt

from pneumaroll.layout import CORNERS
from pneumaroll.truck import ALL_CORNERS

TRUCK_SIGNALS = tuple(f"x_{c}" for c in CORNERS) + tuple(f"F_tire_{c}" for c in ALL_CORNERS)
PNEUMATIC_SIGNALS = tuple(f"p_{c}" for c in CORNERS)


class StepExtremes:
    """Per output, the states at the steps of its minimum and maximum (see the module)."""

    def __init__(self):
        self.names = []
        self._ports = None
        self._low = self._high = None
        self._snapshots = {}  # step time -> values of all names at that step

    def _attach(self, master):
        system = master.system
        ports = []
        for prefix, instance, wanted in (("truck", system.truck, TRUCK_SIGNALS),
                                         ("pneumatics", system.pneumatics, PNEUMATIC_SIGNALS)):
            names = [n for n in wanted if n in instance.variables]  # a swapped-in FMU may lack some
            if names:
                ports.append((instance, instance.port(names)))
                self.names += [f"{prefix}.{n}" for n in names]
        self._ports = ports
        n = len(self.names)
        self._low, self._high = [float("inf")] * n, [float("-inf")] * n
        self._low_at, self._high_at = [None] * n, [None] * n

    def observe(self, master, t):
        """Read the outputs after the step that ended at ``t``."""
        # Plain lists: for fourteen numbers they are several times faster than numpy here.
        if self._ports is None:
            self._attach(master)
        values = []
        for instance, port in self._ports:
            values += instance.get(port)
        low, high, changed = self._low, self._high, False
        # Most steps move no extreme: compared in C first (map over operator), walked only
        # when one moved.
        if not (any(map(lt, values, low)) or any(map(gt, values, high))):
            return
        for i, v in enumerate(values):
            if v < low[i]:
                low[i], self._low_at[i], changed = v, t, True
            if v > high[i]:
                high[i], self._high_at[i], changed = v, t, True
        if not changed:
            return
        self._snapshots[t] = values
        if len(self._snapshots) > 4 * len(values):  # drop states no extreme refers to
            kept = set(self._low_at) | set(self._high_at)
            self._snapshots = {k: v for k, v in self._snapshots.items() if k in kept}

    def as_metadata(self):
        """``{"time": [...], name: [...]}``: the states at the extremes, by time."""
        kept = sorted(t for t in set(self._low_at) | set(self._high_at) if t is not None) \
            if self.names else []
        out = {"time": kept}
        for j, name in enumerate(self.names):
            out[name] = [float(self._snapshots[t][j]) for t in kept]
        return out
