"""A pneumatic-interface FMU for tests: linear airsprings whose steps are slow, and whose step
at ``hang_at`` never returns (it sleeps for an hour), as a stuck third-party FMU would.

Parameters: ``step_delay`` (wall-clock seconds each step sleeps) and ``hang_at`` (simulated
time from which ``do_step`` hangs; negative: never).  Built with its base,
``pneumaroll_test_linear_pneumatics.py``, as a project file.
"""
import time

from pythonfmu import Fmi2Causality, Fmi2Variability, Real

from pneumaroll_test_linear_pneumatics import LinearPneumatics


class PneumarollTestHangingPneumatics(LinearPneumatics):
    description = "test FMU: linear airsprings with slow steps that hang at t = hang_at"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.step_delay = 0.0
        self.hang_at = -1.0
        self.register_variable(Real("step_delay", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("hang_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        if 0.0 <= self.hang_at <= current_time + 1e-9:
            time.sleep(3600.0)
        if self.step_delay > 0.0:
            time.sleep(self.step_delay)
        return True
