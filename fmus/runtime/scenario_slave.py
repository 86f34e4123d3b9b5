"""The scenario FMU: plays a scenario's truck inputs ``a_y`` and ``z_r_fl ... z_r_rr``, or for a
steered scenario the yaw plane's ``steer`` and ``speed`` and the road heights.

The scenario is data in the FMU's own resources (:data:`SCENARIO_FILE`, written by the build),
so the FMU needs no parameter to be set: every importer, whatever it does with parameter
bindings, plays the same manoeuvre.  The file holds::

    {"format": 1, "name": "cornering", "description": "...",
     "stop_time": 15.0, "step": 0.001,
     "inputs": {"a_y": {"type": "trapezoid", "amplitude": -1.471, ...}}}

with signals in the SI data form of the physics package's ``signal_data`` module; an input
not listed is 0.  The outputs at time ``t`` are the signals' values at ``t``, so a master that
hands them on after each step gives the truck the input at the start of its next step, as the
pneumaroll master does.
"""
from __future__ import annotations

import hashlib
import importlib
import json
import uuid
from pathlib import Path

from .slave_support import PneumarollSlave

SCENARIO_FILE = "pneumaroll_scenario.json"
SCENARIO_FORMAT = 1
OUTPUTS = ("a_y", "z_r_fl", "z_r_fr", "z_r_ml", "z_r_mr", "z_r_rl", "z_r_rr")
STEERED_OUTPUTS = ("steer", "speed") + OUTPUTS[1:]
"""A steered scenario's outputs (its file's inputs hold ``steer``): the yaw plane's inputs, the
road heights; the truck's ``a_y`` is the yaw plane's."""


def outputs_of(scenario):
    """The outputs of the scenario FMU playing the scenario document ``scenario``."""
    return STEERED_OUTPUTS if "steer" in scenario.get("inputs", {}) else OUTPUTS


class _NoParameters:
    """The scenario FMU has no parameters: its scenario is resource data."""

    @staticmethod
    def table():
        return []

    def __init__(self, **values):
        pass


class ScenarioSlave(PneumarollSlave):
    """Outputs the scenario's truck inputs as functions of time (no state, no inputs)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        de = self.default_experiment
        de.stop_time = float(self.scenario.get("stop_time", de.stop_time))
        de.step_size = float(self.scenario.get("step", de.step_size))
        if self.scenario.get("description"):
            self.description = f"{self.model_description}: {self.scenario['description']}"

    def _param_class(self):
        return _NoParameters

    def _declare_io(self):
        path = Path(self.resources) / SCENARIO_FILE
        self.scenario_text = path.read_text() if path.is_file() else "{}"
        self.scenario = json.loads(self.scenario_text)
        fmt = self.scenario.get("format", SCENARIO_FORMAT)
        if fmt != SCENARIO_FORMAT:
            raise ValueError(f"{SCENARIO_FILE} has format {fmt!r}, this FMU reads {SCENARIO_FORMAT}")
        # Units and display units are those of the truck's or yaw plane's inputs they feed.
        interface = self.phys.interface
        feeds = {v.name: v for v in interface.yaw_plane_interface().inputs}
        feeds.update({v.name: v for v in interface.truck_interface().inputs})
        self.played = outputs_of(self.scenario)
        self._register_outputs([feeds[name] for name in self.played], _describe_scenario)

    def _build_model(self, params):
        data = importlib.import_module(f"{self.phys.__name__}.signal_data")
        inputs = self.scenario.get("inputs", {})
        unknown = sorted(set(inputs) - set(self.played))
        if unknown:
            raise ValueError(f"{SCENARIO_FILE}: unknown input {unknown[0]!r}")
        zero = data.signals.Constant(0.0)
        self.signals = [data.from_data(inputs[n], f"inputs.{n}") if n in inputs else zero
                        for n in self.played]

    def _step(self, H, t_end):
        pass  # nothing to integrate: the outputs are the signals at the new time

    def _compute_outputs(self, count):
        t = self._t
        return [float(signal(t)) for signal in self.signals]

    def _core_state(self):
        return []

    def _set_core_state(self, state):
        pass

    def _input_values(self):
        return []

    def _set_input_values(self, values):
        pass

    def _output_dependencies(self):
        return {name: [] for name in self.played}

    def to_xml(self, model_options=None):
        """modelDescription.xml with a GUID that also depends on the scenario played."""
        root = super().to_xml(model_options)
        digest = hashlib.sha256(self.scenario_text.encode()).hexdigest()[:16]
        fmi3 = self.fmi_version == 3
        guid = uuid.uuid5(uuid.NAMESPACE_URL, f"pneumaroll{'-fmi3' if fmi3 else ''}:"
                                              f"{self.modelName}:{self.manifest['hash']}:{digest}")
        root.set("instantiationToken" if fmi3 else "guid", f"{{{guid}}}")
        return root


def _describe_scenario(name):
    if name == "steer":
        return "Front wheels' steer angle of the scenario, ISO 8855 (> 0 turns left), to the yaw plane"
    if name == "speed":
        return "Forward speed of the scenario, to the yaw plane"
    if name == "a_y":
        return ("Vehicle lateral acceleration of the scenario, ISO 8855 (towards the turn "
                "centre; right turn < 0), to the truck")
    return f"Road height under the {name[4:]} tire, to the truck"
