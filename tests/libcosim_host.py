"""libcosim (``libcosimpy``) as a host for the FMU tests: a truck and a pneumatic FMU coupled
by their x, v and F ports, the truck's roll after each step."""
from __future__ import annotations

from fmu_host import PNEU_F, TRUCK_XV


def libcosim_roll(truck_fmu, pneumatic_fmu, H, N, a_y):
    """The truck's roll [rad] after each of the N steps of H [s] of a libcosim run of
    ``truck_fmu`` and ``pneumatic_fmu`` (paths), with the truck's ``a_y`` [m/s2] an initial
    value."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_step_size(int(round(H * 1e9)))  # nanoseconds
    ti = ex.add_local_slave(CosimLocalSlave(fmu_path=str(truck_fmu), instance_name="truck"))
    pi = ex.add_local_slave(CosimLocalSlave(fmu_path=str(pneumatic_fmu), instance_name="pneu"))
    tv = {v.name.decode(): v.reference for v in ex.slave_variables(ti)}
    pv = {v.name.decode(): v.reference for v in ex.slave_variables(pi)}
    for name in TRUCK_XV:
        assert ex.connect_real_variables(ti, tv[name], pi, pv[name]) == 0
    for name in PNEU_F:
        assert ex.connect_real_variables(pi, pv[name], ti, tv[name]) == 0
    assert ex.real_initial_value(ti, tv["a_y"], a_y)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    roll = []
    for _ in range(N):
        assert ex.step()
        roll.append(observer.last_real_values(ti, [tv["roll"]])[0])
    return roll
