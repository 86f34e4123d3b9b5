"""The word for the pneumatic plumbing a run uses: ``layout`` (``"oe"`` or ``"balanced"``).

``suspension`` is its deprecated alias.  It is still accepted where users wrote it: the CLI
option ``--suspension``, the keyword ``suspension=`` of :func:`~.single_run.run`, the key
``suspensions`` of scenario files and sweep specs.  Files pneumaroll writes carry a
``suspension`` entry beside each ``layout`` one, with the same value, because other tools read
them.
"""
from __future__ import annotations

from pneumaroll.layout import BUILTIN_NAMES

LAYOUTS = BUILTIN_NAMES
"""The pneumatic layouts a run, an SSP package or a sweep can use by name (each has an FMU):
the built-in layout files."""

DEFAULT_LAYOUT = "balanced"

ALIAS = "suspension"
"""The deprecated word for ``layout``, in keywords, options and written files."""

LIST_KEY, LIST_ALIAS = "layouts", "suspensions"
"""The key of a scenario file or sweep spec listing layouts, and its deprecated alias."""


def layout_keyword(layout, suspension, where, default=DEFAULT_LAYOUT):
    """The layout of a call that takes ``layout=`` and its alias ``suspension=``.

    Raises
    ------
    TypeError
        Both are given (one line naming ``where``, the function).
    """
    if suspension is None:
        return default if layout is None else layout
    if layout is not None:
        raise TypeError(f"{where} got layout={layout!r} and its alias suspension={suspension!r}: "
                        "give layout only")
    return suspension


def layouts_entry(doc, error, default=LAYOUTS):
    """The value of ``layouts`` in a user's document (or of its alias ``suspensions``).

    Parameters
    ----------
    doc : dict
        The parsed scenario file or sweep spec.
    error : callable
        Makes the exception to raise from a message (both keys given).
    default
        Returned when neither key is there.
    """
    if LIST_KEY in doc and LIST_ALIAS in doc:
        raise error(f"{LIST_KEY!r} and its alias {LIST_ALIAS!r} are both given: keep "
                    f"{LIST_KEY!r} only")
    return doc.get(LIST_KEY, doc.get(LIST_ALIAS, default))


def with_alias(record, layout):
    """``record`` with ``layout`` and its alias ``suspension`` (read by other tools) set."""
    return {**record, "layout": layout, ALIAS: layout}
