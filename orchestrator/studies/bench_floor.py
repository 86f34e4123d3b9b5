"""Trivial pythonfmu FMUs for the bench's *floor*: the cost of the FMI exchange alone.

:func:`build_floor_fmu` writes, for one real FMU, a pythonfmu script with exactly the same
Real inputs and outputs (names taken from the real FMU's modelDescription.xml) whose
``do_step`` does nothing, and builds it with pythonfmu into a work folder.  The master loop
run over such a pair costs what any pythonfmu FMU pair with this interface must cost: the
FMI calls, pythonfmu's per-variable getters and setters, and the master's own bookkeeping.

The floor FMUs use pythonfmu exactly as documented (attributes registered as variables, the
default ``get_real``/``set_real``); they are never faster than a plain pythonfmu FMU can be.
Each script has a module name unique to its interface (``pneumaroll_floor_<kind>_<hash>``):
two FMUs whose scripts share a module name collide in one host process (pythonfmu imports the
script by that name, so the second FMU would get the first one's module and fail to instantiate).
Built FMUs are reused while their script is unchanged.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

_TEMPLATE = '''"""Floor FMU for the pneumaroll bench: the interface of {model}, no arithmetic."""
import sys

from pythonfmu import Fmi2Causality, Fmi2Slave, Real

INPUTS = {inputs!r}
OUTPUTS = {outputs!r}
_KEPT = []


class {cls}(Fmi2Slave):
    """{n_in} Real inputs and {n_out} Real outputs; ``do_step`` does nothing."""

    description = "pneumaroll bench floor: interface of {model}, no arithmetic"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu 0.7.0's findClass releases a borrowed reference to this module's dict on
        # every instantiation (see pneumaroll.fmus.runtime.slave_support): hold one per instance.
        _KEPT.append(sys.modules[type(self).__module__].__dict__)
        for name in INPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in OUTPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        return True
'''

def interface(fmu_path):
    """``(inputs, outputs)``: names of the Real inputs and outputs of an FMU, in
    value-reference order."""
    from fmpy import read_model_description
    md = read_model_description(str(fmu_path))
    real = sorted((v for v in md.modelVariables if v.type == "Real"),
                  key=lambda v: v.valueReference)
    return ([v.name for v in real if v.causality == "input"],
            [v.name for v in real if v.causality == "output"])


def floor_script(kind, model, inputs, outputs):
    """``(module_name, source)`` of the floor FMU script for one interface."""
    digest = hashlib.sha256(json.dumps([inputs, outputs]).encode()).hexdigest()[:10]
    module = f"pneumaroll_floor_{kind}_{digest}"
    cls = "Floor" + "".join(part.capitalize() for part in kind.split("_")) + digest
    return module, _TEMPLATE.format(model=model, inputs=list(inputs), outputs=list(outputs),
                                    cls=cls, n_in=len(inputs), n_out=len(outputs))


def build_floor_fmu(kind, fmu_path, out_dir):
    """Build (or reuse) the floor FMU with the interface of ``fmu_path``; returns its path.

    Parameters
    ----------
    kind : str
        A short label (``"truck"``, ``"oe"`` ...) that goes into the module name.
    fmu_path : path-like
        The real FMU whose interface is copied.
    out_dir : path-like
        Work folder; holds ``<module>.py`` and ``<module>.fmu``.
    """
    from fmpy import read_model_description
    inputs, outputs = interface(fmu_path)
    model = read_model_description(str(fmu_path)).modelName
    module, source = floor_script(kind, model, inputs, outputs)
    out_dir = Path(out_dir).resolve()  # the builder runs in another folder
    out_dir.mkdir(parents=True, exist_ok=True)
    script = out_dir / f"{module}.py"
    target = out_dir / f"{module}.fmu"
    if target.is_file() and script.is_file() and script.read_text() == source:
        return target
    script.write_text(source)
    from pneumaroll.fmus.builder.build import pythonfmu_build
    pythonfmu_build(script, target)
    return target
