"""The time of one RK4 sub-step of a layout's network, compiled and in Python
(``pneumaroll bench``).

Measured on the physics directly, in this process, at a deflected state with warm junction
guesses (the case of nearly every sub-step of a run):

* ``substep_python_us``: one call of the generated Python kernel;
* ``substep_c_us``: one sub-step inside the compiled kernel's one call per communication step
  (a call of :data:`_BATCH` sub-steps, divided), what a step of the FMU costs per sub-step;
* ``substep_c_call_us``: one call of the compiled sub-step from Python, through ctypes with
  its argument and result lists (the path of a run with transport delay).

Each is the fastest of ``repeat`` rounds.
"""
from __future__ import annotations

import time

from pneumaroll.kernel_native import native_kernel
from pneumaroll.layout import get_layout
from pneumaroll.network import PneumaticNetwork

KEYS = ("substep_python_us", "substep_c_us", "substep_c_call_us")
"""The keys :func:`time_substeps` adds to a layout's bench entry."""

_BATCH = 400
_H = 1e-3


def _fastest(call, count, repeat):
    best = None
    for _ in range(max(1, int(repeat))):
        t0 = time.perf_counter()
        for _ in range(count):
            call()
        wall = (time.perf_counter() - t0) / count
        best = wall if best is None else min(best, wall)
    return best


def time_substeps(layout, repeat=3, count=400):
    """``{key: microseconds}`` (:data:`KEYS`) for the layout's default network."""
    net = PneumaticNetwork(get_layout(layout) if isinstance(layout, str) else layout)
    native = native_kernel(net.plan, net.kernel_constants())
    nj = len(net.plan.junctions)
    x0, v, acc = [0.02, -0.02, 0.01, -0.01], [0.1, -0.1, 0.05, -0.05], [0.0] * 4
    y = net.initial_state()
    pj, dpj = [0.0] * nj, [0.0] * nj
    for _ in range(20):  # warm junction guesses, and a state away from rest
        y, _ = net.substep(y, x0, v, acc, 0.0, _H, None, pj, dpj)

    def python():
        net.substep(y, x0, v, acc, 0.0, _H, None, list(pj), list(dpj))

    def c_call():
        native.substep(y, x0, v, acc, 0.0, _H, None, list(pj), list(dpj))

    def c_batch():
        native.step(y, x0, v, acc, _BATCH * _H, _BATCH, list(pj), list(dpj))

    return {"substep_python_us": 1e6 * _fastest(python, count, repeat),
            "substep_c_us": 1e6 * _fastest(c_batch, max(1, count // 20), repeat) / _BATCH,
            "substep_c_call_us": 1e6 * _fastest(c_call, count, repeat)}
