"""A pneumatic-interface FMU for tests: linear airsprings that raise during doStep at t >= 3 s.

Built with its base, ``pneumaroll_test_linear_pneumatics.py``, as a project file.
"""
from pneumaroll_test_linear_pneumatics import LinearPneumatics

FAIL_AT = 3.0


class PneumarollTestFailingPneumatics(LinearPneumatics):
    description = "test FMU: linear airsprings that fail at t = 3 s"

    def do_step(self, current_time, step_size):
        if current_time + step_size > FAIL_AT + 1e-9:
            raise RuntimeError(f"test failure injected at t = {current_time + step_size:.3f} s")
        return True
