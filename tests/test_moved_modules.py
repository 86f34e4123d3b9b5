"""The orchestrator's old module paths, from before it was split into layer packages, still
import (with a ``DeprecationWarning``) and give the very module at the new place."""
import subprocess
import sys

CHECK = r'''
import importlib, warnings
import pneumaroll.orchestrator as o
for old, new in o.MOVED_MODULES.items():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        module = importlib.import_module(f"pneumaroll.orchestrator.{old}")
    assert module is importlib.import_module(f"pneumaroll.orchestrator.{new}"), old
    assert module.__spec__.name == f"pneumaroll.orchestrator.{new}", old
    assert any(issubclass(w.category, DeprecationWarning) and new in str(w.message)
               for w in caught), old
from pneumaroll.orchestrator.run import run
from pneumaroll.orchestrator.engine.single_run import run as new_run
assert run is new_run and o.run is run and callable(o.run)
print(len(o.MOVED_MODULES))
'''


def test_every_old_module_path_is_the_moved_module_with_a_warning():
    proc = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert int(proc.stdout) >= 30


def test_the_moved_table_names_only_modules_that_exist_at_their_new_place():
    """A new module the table points to must exist (a typo would alias nothing)."""
    import importlib.util

    import pneumaroll.orchestrator as o
    missing = [new for new in o.MOVED_MODULES.values()
               if importlib.util.find_spec(f"pneumaroll.orchestrator.{new}") is None]
    assert not missing, missing
