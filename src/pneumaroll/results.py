"""Labelled simulation results: a time-first structured array with dotted signal names.

Signal paths follow ``"<model>.<variable>"`` (``"truck.roll"``, ``"pneumatics.p_ml"``), the
same names the FMUs and the CLI's CSV files use.
"""
from __future__ import annotations

import numpy as np

from . import interface
from .constants import P_ATM
from .naming import did_you_mean


class SimulationResult:
    """Result of a simulation.

    Parameters
    ----------
    data : numpy structured array
        First field ``time``, then one field per signal.
    success : bool
        Whether the run reached its stop time.
    message : str
        Why it stopped.
    metadata : dict
        What produced it (scenario, parameters, algorithm, step, versions ...).
    """

    def __init__(self, data, success=True, message="", metadata=None):
        if data.dtype.names is None or data.dtype.names[0] != "time":
            raise ValueError("result data must be a structured array with 'time' first")
        self.data = data
        self.success = bool(success)
        self.message = message
        self.metadata = dict(metadata or {})

    @classmethod
    def from_columns(cls, time, columns, **kwargs):
        names = ["time"] + list(columns)
        data = np.zeros(len(time), dtype=[(n, np.float64) for n in names])
        data["time"] = time
        for name, values in columns.items():
            data[name] = values
        return cls(data, **kwargs)

    @property
    def names(self):
        return list(self.data.dtype.names)

    @property
    def time(self):
        return self.data["time"]

    def __getitem__(self, name):
        try:
            return self.data[name]
        except (ValueError, KeyError):
            hint = did_you_mean(name, self.names)
            raise KeyError(f"no signal {name!r} in the result{hint}") from None

    def __contains__(self, name):
        return name in self.data.dtype.names

    def __len__(self):
        return len(self.data)

    def to_pandas(self):
        import pandas as pd
        return pd.DataFrame({n: self.data[n] for n in self.names[1:]},
                            index=pd.Index(self.data["time"], name="time"))

    def in_display_units(self, name):
        """A signal in its display unit (deg, in, lbf, psi gauge, g/s ...: the interface
        table's) and the unit's name; a signal without one stays SI."""
        values = self[name]
        var = interface.find(name, self.metadata)
        shown = var.display_unit if var is not None else None
        if shown is None:
            return values, var.unit if var is not None else ""
        if shown.name == "psi":  # absolute pressures are shown as gauge, like the paper's
            return (values - self.metadata.get("p_atm", P_ATM)) / shown.factor, "psig"
        return shown.from_si(values), shown.name

    def plot(self, *names, ax=None, label=None, **kwargs):
        """Plot signals against time in display units; returns the axes."""
        import matplotlib.pyplot as plt
        if ax is None:
            _, ax = plt.subplots()
        units = []
        for name in names:
            values, unit = self.in_display_units(name)
            ax.plot(self.time, values, label=label or name, **kwargs)
            units.append(unit)
        shown = sorted(set(units), key=units.index)
        ax.set_ylabel(", ".join(f"[{u}]" for u in shown if u))
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
        ax.legend()
        return ax
