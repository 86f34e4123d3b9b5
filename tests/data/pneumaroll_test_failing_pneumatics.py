"""A pneumatic-interface FMU for tests: linear airsprings that raise during doStep at t >= 3 s.

It has the coupling interface of docs/model.md section 5 (x, v in; F out) and nothing else, as a
third-party FMU would.
"""
import sys

from pythonfmu import Fmi2Causality, Fmi2Slave, Real

CORNERS = ("ml", "mr", "rl", "rr")
F0 = 482633.0 * 0.048387
RATE = 174133.7
FAIL_AT = 3.0
_KEPT = []  # pythonfmu 0.7.0 findClass drops one reference to this module's dict per instance


class PneumarollTestFailingPneumatics(Fmi2Slave):
    description = "test FMU: linear airsprings that fail at t = 3 s"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _KEPT.append(sys.modules[type(self).__module__].__dict__)
        for c in CORNERS:
            setattr(self, f"x_{c}", 0.0)
            setattr(self, f"v_{c}", 0.0)
            self.register_variable(Real(f"x_{c}", causality=Fmi2Causality.input))
            self.register_variable(Real(f"v_{c}", causality=Fmi2Causality.input))
        for c in CORNERS:
            self.register_variable(Real(f"F_{c}", causality=Fmi2Causality.output,
                                        getter=lambda c=c: F0 + RATE * getattr(self, f"x_{c}")))

    def do_step(self, current_time, step_size):
        if current_time + step_size > FAIL_AT + 1e-9:
            raise RuntimeError(f"test failure injected at t = {current_time + step_size:.3f} s")
        return True
