"""The coupled system as an SSP 1.0 package (System Structure and Parameterization).

- :mod:`.profile`: the subset of SSP 1.0 that libcosim, Ecos and fmpy all read (names,
  namespaces, media types);
- :mod:`.archive`: deterministic zip archives (fixed timestamps and order);
- :mod:`.export`: ``pneumaroll export-ssp`` (truck, pneumatics and a scenario FMU, their
  connections, a named parameter set and the default experiment);
- :mod:`.package`: reading and validating a package, and recognising the coupling interface
  in it (``pneumaroll run FILE.ssp``).
"""
from pneumaroll.errors import UserError


class SspError(UserError):
    """An SSP package cannot be written, read or run; the message is one line."""
