"""The root of every error pneumaroll raises on purpose.

``PneumarollError`` is the one base to catch. ``UserError`` marks a problem with what a user
gave (a parameter, a scenario, a file, an option): it also subclasses ``ValueError``, so code
that catches ``ValueError`` keeps working, and the CLI prints it as one line with exit code 2.
Programming errors are never subclasses of these: they stay ordinary exceptions with a traceback.
"""


class PneumarollError(Exception):
    """Base of every error raised on purpose by pneumaroll."""


class UserError(PneumarollError, ValueError):
    """A problem with user input; the message is one line that names what is wrong."""


class PhysicsError(PneumarollError, ValueError):
    """A state or input left the model's domain; the message names the variable and value.

    The FMUs answer it by discarding the step (``fmi2Discard``, state kept); any other
    exception inside a step is a bug and ends the call with ``fmi2Error``."""
