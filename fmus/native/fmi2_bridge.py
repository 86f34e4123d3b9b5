"""Python half of the pneumaroll FMI 2.0 wrapper (run by the FMU's binary, not imported).

The binary (``fmi2_cs.c``) executes this file once per process in a namespace of its own and
calls the functions below for everything that is easier in Python than in C: finding the slave
class, describing its variables, draining its log queue, formatting an exception, checking and
(de)serialising FMU states.  The calls that carry the simulation's data (``do_step``,
``get_real``, ``set_real``) go from C straight to the slave object.  Only the standard library
is used.
"""
import importlib
import math
import sys
import traceback
from pathlib import Path

TYPE_CODES = {"Real": 0, "Integer": 1, "Boolean": 2, "String": 3}
CAUSALITY_CODES = {"parameter": 0, "calculatedParameter": 1, "input": 2, "output": 3,
                   "local": 4, "independent": 5}
VARIABILITY_CODES = {"constant": 0, "fixed": 1, "tunable": 2, "discrete": 3, "continuous": 4}


def configure(paths):
    """Append an interpreter's ``sys.path`` entries (site-packages) found by the binary when it
    started this interpreter itself."""
    for entry in paths:
        if entry and entry not in sys.path:
            sys.path.append(entry)


def _is_slave_class(obj):
    return isinstance(obj, type) and any(base.__name__ == "Fmi2Slave" for base in obj.__mro__[1:])


def slave_class(resources):
    """The Fmi2Slave subclass of the FMU's script (named in ``resources/slavemodule.txt``): the
    one defined in that module with the longest inheritance chain, as pythonfmu's builder picks
    it."""
    if resources not in sys.path:
        sys.path.insert(0, resources)
    module_name = (Path(resources) / "slavemodule.txt").read_text().strip()
    module = importlib.import_module(module_name)
    classes = [obj for obj in vars(module).values()
               if _is_slave_class(obj) and obj.__module__ == module.__name__
               and not getattr(obj, "__abstractmethods__", None)]
    if not classes:
        raise ImportError(f"no Fmi2Slave subclass in {module_name}")
    return max(classes, key=lambda cls: len(cls.__mro__))


def create(cls, instance_name, resources, visible):
    """A new slave object (``fmi2Instantiate``, ``fmi2Reset``)."""
    return cls(instance_name=instance_name, resources=resources, visible=bool(visible))


def variables(slave):
    """``(vr, type, causality, variability, name)`` of every registered variable, as codes."""
    table = []
    for vr, var in slave.vars.items():
        table.append((int(vr), TYPE_CODES.get(type(var).__name__, -1),
                      CAUSALITY_CODES.get(var.causality.name, -1),
                      VARIABILITY_CODES.get(var.variability.name, -1), str(var.name)))
    return table


def drain(queue):
    """The slave's queued log messages as ``(status, category, text)``; empties the queue."""
    messages = [(int(m.status), str(m.category or ""), str(m.msg)) for m in queue]
    del queue[:len(messages)]
    return messages


def describe_exception(kind, value, tb=None):
    """An exception raised by the slave as one text: its one-line reason first (a host that
    shows one line shows why), then the traceback."""
    reason = str(value).splitlines()[0] if str(value) else ""
    first = f"{kind.__name__}: {reason}" if reason else kind.__name__
    return first + "\n" + "".join(traceback.format_exception(kind, value, tb)).rstrip()


def _first_non_finite(value, where):
    if isinstance(value, float):
        return None if math.isfinite(value) else (where, value)
    if isinstance(value, dict):
        items = value.items()
    elif isinstance(value, (list, tuple)):
        items = enumerate(value)
    else:
        return None
    for key, item in items:
        found = _first_non_finite(item, f"{where}[{key!r}]" if where else repr(key))
        if found:
            return found
    return None


def check_state(state):
    """Refuse an FMU state holding NaN or infinity anywhere: no model state of these FMUs is
    meaningful with one, and every later step would be discarded."""
    found = _first_non_finite(state, "")
    if found:
        raise ValueError(f"the state holds a non-finite value {found[1]!r} at {found[0]}")


MACHINE_KEY = "__fmi2_machine__"
"""Key under which a serialised state carries the wrapper's own part: the FMI state-machine
state and the time of the last step (the slave's state keeps its JSON form otherwise)."""


def state_to_bytes(slave, state, machine, time):
    if isinstance(state, dict):
        state = dict(state, **{MACHINE_KEY: [int(machine), float(time)]})
    return type(slave)._fmu_state_to_bytes(state)


def state_from_bytes(slave, data):
    """``(state, machine state or -1, time)`` of a serialised state."""
    state = type(slave)._fmu_state_from_bytes(bytes(data))
    machine, time = state.pop(MACHINE_KEY, (-1, 0.0)) if isinstance(state, dict) else (-1, 0.0)
    if not (isinstance(machine, int) and isinstance(time, (int, float))
            and not isinstance(time, bool) and math.isfinite(time)):
        raise ValueError(f"the wrapper's part of the state ({machine!r}, {time!r}) is not a "
                         "state-machine state and a finite time")
    check_state(state)  # refused here, not only when it is set
    slave._check_fmu_state(state)
    return state, int(machine), float(time)


def model_attribute(resources, attribute):
    """An attribute of the modelDescription.xml beside ``resources`` ("" when there is none):
    the token an instantiation must match, ``guid`` (FMI 2.0) or ``instantiationToken`` (3.0)."""
    import xml.etree.ElementTree as ElementTree
    path = Path(resources).parent / "modelDescription.xml"
    if not path.is_file():
        return ""
    return ElementTree.parse(path).getroot().get(attribute, "")
