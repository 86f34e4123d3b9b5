"""A pneumatic-interface FMU for tests: linear airsprings whose steps are slow, and whose step
at ``hang_at`` never returns (it sleeps for an hour), as a stuck third-party FMU would.

Parameters: ``step_delay`` (wall-clock seconds each step sleeps) and ``hang_at`` (simulated
time from which ``do_step`` hangs; negative: never).
"""
import sys
import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

CORNERS = ("ml", "mr", "rl", "rr")
F0 = 482633.0 * 0.048387
RATE = 174133.7
_KEPT = []  # pythonfmu 0.7.0 findClass drops one reference to this module's dict per instance


class PneumarollTestHangingPneumatics(Fmi2Slave):
    description = "test FMU: linear airsprings with slow steps that hang at t = hang_at"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _KEPT.append(sys.modules[type(self).__module__].__dict__)
        self.step_delay = 0.0
        self.hang_at = -1.0
        self.register_variable(Real("step_delay", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("hang_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        for c in CORNERS:
            setattr(self, f"x_{c}", 0.0)
            setattr(self, f"v_{c}", 0.0)
            self.register_variable(Real(f"x_{c}", causality=Fmi2Causality.input))
            self.register_variable(Real(f"v_{c}", causality=Fmi2Causality.input))
        for c in CORNERS:
            self.register_variable(Real(f"F_{c}", causality=Fmi2Causality.output,
                                        getter=lambda c=c: F0 + RATE * getattr(self, f"x_{c}")))

    def do_step(self, current_time, step_size):
        if 0.0 <= self.hang_at <= current_time + 1e-9:
            time.sleep(3600.0)
        if self.step_delay > 0.0:
            time.sleep(self.step_delay)
        return True
