"""Component benches of the paper (Figures 5-8), run on the physics library directly.

``airspring-bench``: one closed airspring at 70 psig and 10 in, bottom fixed, compression
swept slowly over +-amplitude (the sweep is quasi-static, so the result is the closed-spring
curve: volume, pressure and force against deflection).

``valve-bench``: the leveling valve alone (no check valve: that is a separate component),
ports P and T at atmosphere, port A held at each pressure in turn, the arm swept over its
range: mass flow through P (``P->A`` positive, so negative here) and T, and the flow areas.
"""
from __future__ import annotations

import numpy as np

from pneumaroll.airspring import Airspring
from pneumaroll.interface import VALVE_BENCH_PRESSURES, airspring_bench_interface, valve_bench_interface
from pneumaroll.results import SimulationResult
from pneumaroll.units import INCH
from pneumaroll.valve import LevelingValveModel

from ..inputs.quantities import quantity


def airspring_bench(params, amplitude=0.1016, points=401, stop_time=1.0):
    spring = Airspring.from_params(params)
    t = np.linspace(0.0, stop_time, int(points))
    x = -amplitude + 2.0 * amplitude * t / stop_time  # extension to compression
    m = spring.m0
    values = (x, [spring.volume(xi) for xi in x], [spring.pressure(m, xi) for xi in x],
              [spring.area(xi) for xi in x], [spring.force(m, xi) for xi in x])
    names = airspring_bench_interface().output_names  # x, V, p, A, F
    columns = {f"bench.{n}": np.asarray(v) for n, v in zip(names, values)}
    return SimulationResult.from_columns(t, columns, metadata={"bench": "airspring"})


def valve_bench(params, port_pressures_gauge=VALVE_BENCH_PRESSURES, arm_range=INCH, points=401,
                stop_time=1.0):
    valve = LevelingValveModel.from_params(params)
    valve = LevelingValveModel(valve.dead_band, valve.x_ramp, valve.area_supply,
                               valve.area_exhaust, valve.b, valve.laminar_ratio, check_valve=False)
    t = np.linspace(0.0, stop_time, int(points))
    arm = -arm_range + 2.0 * arm_range * t / stop_time
    p_atm, T = params.p_atm, params.T0
    areas = np.array([valve.flow_areas(a) for a in arm])
    values = [arm, areas[:, 0], areas[:, 1]]
    for pg in port_pressures_gauge:
        flows = np.array([valve.port_flows(a, p_atm + pg, T, p_atm, T, p_atm, T) for a in arm])
        values += [flows[:, 0], flows[:, 1]]
    # arm, area_P, area_T, then mdot_P and mdot_T at each pressure
    names = valve_bench_interface(tuple(port_pressures_gauge)).output_names
    columns = {f"bench.{n}": v for n, v in zip(names, values)}
    return SimulationResult.from_columns(t, columns, metadata={
        "bench": "valve", "port_pressures_gauge": list(port_pressures_gauge)})


def airspring_bench_scenario(scenario, params):
    """:func:`airspring_bench` with the settings of an ``airspring-bench`` scenario."""
    b = scenario.bench
    return airspring_bench(params, quantity(b.get("amplitude", 0.1016), "bench.amplitude", "m"),
                           int(b.get("points", 401)), scenario.stop_time)


def valve_bench_scenario(scenario, params):
    """:func:`valve_bench` with the settings of a ``valve-bench`` scenario."""
    b = scenario.bench
    return valve_bench(params, [quantity(p, "bench.port_pressures_gauge", "Pa") for p in
                                b.get("port_pressures_gauge", ["29 psi", "44 psi", "58 psi"])],
                       quantity(b.get("arm_range", INCH), "bench.arm_range", "m"),
                       int(b.get("points", 401)), scenario.stop_time)


BENCHES = {"airspring": airspring_bench_scenario, "valve": valve_bench_scenario}
"""The bench of each bench scenario kind (:attr:`.scenarios.ScenarioKind.bench`):
``bench(scenario, pneumatic_params)`` returns its result."""
