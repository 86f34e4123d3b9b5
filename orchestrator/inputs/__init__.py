"""What a run is asked to do, read and checked: scenarios (and the built-in scenario files),
parameter overrides, quantities with units, the time grid, layout names, where the FMUs come
from.
"""
