"""The FMI functions the master calls directly are the ones fmpy declared (argument and result
types), reached through fmpy's public ``dll``, never through its private tables."""
import ast
from pathlib import Path

from pneumaroll.orchestrator.engine import fmu as fmu_module

SOURCE = Path(fmu_module.__file__)


def _called_names():
    """The names ``fmu.py`` looks up in its raw function table (``self._raw["fmi2..."]``, or
    ``self._raw[f"{self.PREFIX}..."]`` in code every FMI version shares: ``fmi2...`` here, and
    ``{self.STATE}`` its spelling of the FMU state)."""
    names = set()
    for node in ast.walk(ast.parse(SOURCE.read_text())):
        if not (isinstance(node, ast.Subscript) and isinstance(node.value, ast.Attribute)
                and node.value.attr == "_raw"):
            continue
        key = node.slice
        if isinstance(key, ast.Constant):
            names.add(key.value)
        elif isinstance(key, ast.JoinedStr):
            # The version's words (PREFIX, STATE) as FMUInstance spells them; nothing else.
            assert all(isinstance(part, ast.Constant) or part.value.attr in ("PREFIX", "STATE")
                       for part in key.values), ast.unparse(key)
            names.add("".join(part.value if isinstance(part, ast.Constant)
                              else getattr(fmu_module.FMUInstance, part.value.attr)
                              for part in key.values))
    return names


def test_fmu_py_reads_no_private_attribute_of_fmpy():
    text = SOURCE.read_text()
    assert "._functions" not in text and "_fmi2Function" not in text


def test_every_function_called_directly_has_fmpys_declared_types(fmus):
    names = _called_names()
    assert {"fmi2DoStep", "fmi2SetReal", "fmi2GetReal", "fmi2Terminate", "fmi2FreeInstance",
            "fmi2Reset", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate"} <= names
    inst = fmu_module.FMUInstance(fmus["TruckMultibody"], "truck")
    try:
        for name in names:
            function = inst._raw[name]
            assert function.argtypes, name  # (a void function has restype None)
            # the very callable fmpy's own wrapper for that function uses
            assert function is getattr(inst._slave.dll, name), name
    finally:
        inst.free()
