"""The recorder a master calls at each output instant: the samples, outside the stepping.

The rows live on the recorder, not on the master, so that the guard's watchdog thread can save
what was recorded should a step never return (it reads only finished rows).
"""
from __future__ import annotations

import numpy as np


class SampleRecorder:
    """Rows of recorded samples (preallocated), the time and energy residual of the last.

    Parameters
    ----------
    names : list of str
        The column names (``"time"`` first).
    capacity : int
        The number of samples the run will record at most.
    """

    def __init__(self, names, capacity):
        self.names = list(names)
        self.rows = np.full((capacity, len(self.names)), np.nan)
        self.n_rows, self.t_recorded, self.residual = 0, 0.0, 0.0

    def record(self, t, row, residual):
        """Store ``row`` (the sample at ``t``; ``residual``: the energy residual so far)."""
        self.rows[self.n_rows] = row
        self.n_rows, self.t_recorded, self.residual = self.n_rows + 1, t, residual

    def table(self, n_rows=None):
        """The first ``n_rows`` samples (default: all recorded) as a time-first structured
        array."""
        n_rows = self.n_rows if n_rows is None else n_rows
        data = np.zeros(n_rows, dtype=[(n, np.float64) for n in self.names])
        for j, n in enumerate(self.names):
            data[n] = self.rows[:n_rows, j]
        return data
