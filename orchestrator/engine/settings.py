"""The settings of one run, as one value: :class:`RunSettings`.

The CLI (from its arguments) or the Python API (from :func:`~.single_run.run`'s keywords)
builds it once; the recording, the comparison and the run read its named fields, and a study
that varies one setting makes a copy with :meth:`RunSettings.replace`.  What is not a setting
but a live object of one run (its progress callback, its :class:`~.guard.RunGuard`, a reused
FMU pair) is passed beside it.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Union

from .registry import DEFAULT_ALGORITHM


@dataclass(frozen=True)
class RunSettings:
    """What to run and how, for one run (or every run of a comparison).

    Parameters
    ----------
    scenario : str or Scenario, optional
        A built-in name, a scenario file, or a loaded scenario (a comparison names its
        scenarios itself and leaves this out).
    layout : str, optional
        The pneumatic layout (``"oe"``, ``"balanced"``).
    vehicle : str or Vehicle, optional
        The vehicle (a built-in name, a vehicle file; None: the paper's tractor, driven by
        the scenario's ``a_y``: :data:`~..inputs.vehicles.DEFAULT_VEHICLE`).
    algorithm : str
        A key of :data:`~.registry.ALGORITHMS`.
    master_options : dict
        Further keyword arguments of the master (``{"tolerance": 1e-5}``).
    step, stop_time, output_interval : float, optional
        The communication step, the stop time and the recorded sample spacing [s] (None: the
        scenario's).
    extrapolation : {0, 1, 2}, optional
        Input extrapolation order (None: the algorithm's default).
    exchange : str
        The masters' exchange order (:data:`~.masters.EXCHANGE_ORDERS`).
    input_derivatives : bool, optional
        Whether the masters give FMUs that take them input derivatives (None: the default,
        :data:`~.masters.DEFAULT_INPUT_DERIVATIVES`).
    overrides : dict
        Parameters by dotted name, merged over the scenario's.
    fmu_dir, truck_fmu, pneumatics_fmu : path, optional
        Where the built FMUs are; FMUs to use instead of the built ones.
    fmi_version : int
        Which of the built FMUs a run takes: the FMI 2.0 ones (2) or the FMI 3.0 ones (3,
        ``<model>_fmi3.fmu``).  FMUs given by file run as their modelDescription says.
    debug_logging : bool
        The FMUs' debug logging.
    time_limit : float, optional
        Wall-clock limit of the invocation [s] (:class:`~.guard.RunGuard`).
    out : path, optional
        The output folder of a recorded run or comparison.
    plots : bool or FigureOptions
        The figures a recorded run draws.
    """

    scenario: Any = None
    layout: Optional[str] = None
    vehicle: Any = None
    algorithm: str = DEFAULT_ALGORITHM
    master_options: dict = field(default_factory=dict)
    step: Optional[float] = None
    stop_time: Optional[float] = None
    output_interval: Optional[float] = None
    extrapolation: Optional[int] = None
    exchange: str = "consistent"
    input_derivatives: Optional[bool] = None
    overrides: dict = field(default_factory=dict)
    fmu_dir: Optional[Union[str, Path]] = None
    truck_fmu: Optional[Union[str, Path]] = None
    pneumatics_fmu: Optional[Union[str, Path]] = None
    fmi_version: int = 2
    debug_logging: bool = False
    time_limit: Optional[float] = None
    out: Optional[Union[str, Path]] = None
    plots: Any = True

    def __post_init__(self):
        # Own copies: a caller's dict changed later does not change these settings.
        object.__setattr__(self, "master_options", dict(self.master_options or {}))
        object.__setattr__(self, "overrides", dict(self.overrides or {}))

    def replace(self, **changes):
        """A copy with ``changes`` (field names) applied."""
        return dataclasses.replace(self, **changes)

    def for_scenario(self, scenario):
        """These settings for ``scenario``: a scenario without co-simulation (a component
        bench) has no step, output grid or extrapolation, so those are left out for it."""
        if getattr(scenario, "co_simulated", True):
            return self.replace(scenario=scenario)
        return self.replace(scenario=scenario, step=None, output_interval=None,
                            extrapolation=None)
