"""Labelled simulation results: a time-first structured array with dotted signal names.

Signal paths follow ``"<model>.<variable>"`` (``"truck.roll"``, ``"pneumatics.p_ml"``), the
same names the FMUs and the CLI's CSV files use.
"""
from __future__ import annotations

import numpy as np

from .constants import G
from .naming import did_you_mean
from .units import DEG, INCH, LBF, PSI

DISPLAY = {
    # variable prefix -> (SI unit, display unit, factor SI per display unit, offset)
    "roll": ("rad", "deg", DEG), "pitch": ("rad", "deg", DEG),
    "heave": ("m", "in", INCH), "x_": ("m", "in", INCH), "v_": ("m/s", "in/s", INCH),
    "F_": ("N", "lbf", LBF), "p_": ("Pa", "psi", PSI),
    "m_": ("kg", "kg", 1.0), "mdot_": ("kg/s", "g/s", 1e-3), "a_y": ("m/s2", "g", G),
}


def display_unit(name):
    """``(si_unit, display_unit, factor)`` for a signal name; ``p_*`` pressures are shown as
    gauge psi by the plotting helpers."""
    var = name.rsplit(".", 1)[-1]
    for prefix, spec in DISPLAY.items():
        if var == prefix or (prefix.endswith("_") and var.startswith(prefix)):
            return spec
    return ("", "", 1.0)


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
        """A signal in the paper's units (deg, in, lbf, psi gauge) and its unit name."""
        _, unit, factor = display_unit(name)
        values = self[name]
        if unit == "psi":
            return (values - self.metadata.get("p_atm", 101325.0)) / factor, "psig"
        return values / factor, unit

    def plot(self, *names, ax=None, label=None, **kwargs):
        """Plot signals against time in display units; returns the axes."""
        import matplotlib.pyplot as plt
        if ax is None:
            _, ax = plt.subplots()
        for name in names:
            values, unit = self.in_display_units(name)
            ax.plot(self.time, values, label=label or name, **kwargs)
            ax.set_ylabel(unit)
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
        ax.legend()
        return ax
