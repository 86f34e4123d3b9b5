"""How one FMU's throughput grows with threads (``pneumaroll bench``'s ``threads``): one
instance per Python thread, each stepped through fmpy's ctypes functions, native FMU or
Python runtime alike.

Each thread steps its own instance ``count`` times by 1 ms, its inputs set before each step and
all its outputs read after it (as :mod:`.bench_calls` does); the instances are made and
initialised first, and the threads start together at a barrier.  ``steps_per_s`` is every
thread's steps over the wall time until the last one ends, the fastest of ``repeat`` rounds;
``scaling`` is the largest thread count's rate over one thread's, both measured in the same
call.  A native FMU shares nothing between instances and fmpy's ctypes calls release the GIL,
so its steps overlap, up to the host's own Python between the calls (which holds the GIL); a
Python-runtime FMU's slave holds the GIL too, so only the C parts of its calls overlap.  On a
machine busy with other work two threads also win a larger share of it than one.
"""
from __future__ import annotations

import threading
import time

from ..engine.fmu import FMUInstance

THREADS = (1, 2)
"""Thread counts timed (the machine the bench was written on has two cores)."""


def _ready_instance(path, name):
    """An initialised instance, the ports of all its inputs and outputs and its start inputs."""
    inst = FMUInstance(path, name)
    inst.setup(0.0, 1e6)
    inst.exit_initialization()
    variables = inst.md.modelVariables
    inputs = inst.port([v.name for v in variables if v.causality == "input"])
    outputs = inst.port([v.name for v in variables if v.causality == "output"])
    return inst, inputs, outputs, inst.get(inputs)


def _steps(ready, count, start_line):
    inst, inputs, outputs, values = ready
    start_line.wait()
    t = inst.time
    for _ in range(count):
        inst.set(inputs, values)
        inst.do_step(t, 1e-3)
        inst.get(outputs)
        t += 1e-3
    inst.time = t


def _round(instances, count):
    """Wall seconds of every instance stepping ``count`` times, each on a thread of its own."""
    start_line = threading.Barrier(len(instances) + 1)
    threads = [threading.Thread(target=_steps, args=(ready, count, start_line)) for ready in instances]
    for thread in threads:
        thread.start()
    start_line.wait()
    t0 = time.perf_counter()
    for thread in threads:
        thread.join()
    return time.perf_counter() - t0


def time_threads(path, name, count=2000, repeat=3, threads=THREADS):
    """``{"native": bool, "steps_per_s": {"1": rate, "2": rate}, "scaling": float}`` of the
    FMU at ``path`` (the thread counts as strings, as in the bench's JSON)."""
    instances = [_ready_instance(path, f"bench-threads-{name}-{k}") for k in range(max(threads))]
    try:
        rates = {}
        for _ in range(max(1, int(repeat))):
            for n in threads:  # interleaved, so that a slow spell of the machine hits all alike
                rate = n * count / _round(instances[:n], count)
                rates[str(n)] = max(rate, rates.get(str(n), 0.0))  # str: the JSON's keys
        native = not instances[0][0].md.coSimulation.needsExecutionTool
    finally:
        for ready in instances:
            ready[0].free()
    return {"native": native, "steps_per_s": rates, "scaling": rates[str(max(threads))] / rates[str(min(threads))]}


def format_threads(threads):
    """The section's lines of the bench table."""
    if not threads:
        return []
    counts = sorted(next(iter(threads.values()))["steps_per_s"], key=int)
    lines = ["", "steps per second on " + " / ".join(map(str, counts))
             + " Python threads (one instance each), scaling:"]
    for name, entry in threads.items():
        rates = " / ".join(f"{entry['steps_per_s'][n]:.0f}" for n in counts)
        runtime = "native" if entry["native"] else "Python runtime"
        lines.append(f"  {name} ({runtime}): {rates}, {entry['scaling']:.2f}x")
    return lines
