"""The base of the pneumatic-interface FMUs for tests: linear airsprings, F = F0 + RATE * x.

It has the coupling interface of docs/model.md section 5 (x, v in; F out) and nothing else, as
a third-party FMU would.  Each test FMU script here subclasses :class:`LinearPneumatics` and is
built with this file as a project file, which pythonfmu bundles into the FMU's ``resources/``.
The scripts keep module names of their own, as pythonfmu needs one per FMU in a process; this
base is the same file in every test FMU, so the copy a process imports first serves them all.
"""
import sys

from pythonfmu import Fmi2Causality, Fmi2Slave, Real

CORNERS = ("ml", "mr", "rl", "rr")
F0 = 482633.0 * 0.048387
RATE = 174133.7
_KEPT = []  # pythonfmu 0.7.0 findClass drops one reference to the script module's dict per instance


class LinearPneumatics(Fmi2Slave):
    """Inputs ``x_<corner>``, ``v_<corner>``; outputs ``F_<corner>`` [N]; steps do nothing."""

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
        return True
