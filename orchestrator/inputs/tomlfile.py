"""Reading the project's TOML documents (scenarios, layouts, sweep specs) with one-line errors.

A document is read up to :data:`MAX_TOML_BYTES` (a larger file, or one that is not a regular
file such as ``/dev/zero``, is refused before it is read), must be UTF-8, and may nest tables
and arrays at most :data:`MAX_DEPTH` deep; each refusal is one line naming the file.
"""
from __future__ import annotations

import os
import stat
import tomllib
from pathlib import Path

MAX_TOML_BYTES = 8 << 20
"""A TOML file larger than this (8 MiB) is refused unread."""
MAX_DEPTH = 32
"""Tables and arrays nested deeper than this are refused (the documents need four)."""


def read_limited(path, error, what, limit):
    """The bytes of the regular file ``path``, refused (``error``, one line) when it is not a
    regular file or larger than ``limit``; at most ``limit + 1`` bytes are ever read."""
    path = Path(path)
    try:
        special = special_file(path)
        if special:  # refused unopened: opening a FIFO waits for a writer forever
            raise error(f"{path}: cannot read {what} (a {special}, not a regular file)")
        # O_NONBLOCK: should a FIFO take the file's place after the check, open() still returns
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as f:
            info = os.fstat(f.fileno())
            if not stat.S_ISREG(info.st_mode):
                raise error(f"{path}: cannot read {what} (not a regular file)")
            if info.st_size > limit:
                raise error(f"{path}: {what} of {info.st_size} bytes, more than the limit of "
                            f"{limit}")
            data = f.read(limit + 1)
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    if len(data) > limit:  # grew while we read it
        raise error(f"{path}: {what} of more than {limit} bytes (the limit)")
    return data


_SPECIAL = ((stat.S_ISFIFO, "FIFO"), (stat.S_ISCHR, "character device"),
            (stat.S_ISBLK, "block device"), (stat.S_ISSOCK, "socket"))


def special_file(path):
    """What ``path`` (through links) is when it is a FIFO, a device or a socket (``"FIFO"``,
    ...), else ``""``; found with ``stat``, never by opening it."""
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return ""
    return next((name for test, name in _SPECIAL if test(mode)), "")


def _depth(doc):
    """The nesting depth of a parsed document (iterative: a deep document is what it checks)."""
    deepest, stack = 0, [(doc, 1)]
    while stack:
        value, depth = stack.pop()
        deepest = max(deepest, depth)
        if depth > MAX_DEPTH:
            break
        children = value.values() if isinstance(value, dict) else value
        stack.extend((v, depth + 1) for v in children if isinstance(v, (dict, list)))
    return deepest


def read_toml(path, error, what="file"):
    """``(document, text)`` of a TOML file; an unreadable, oversized, non-UTF-8, malformed or
    too deeply nested file raises ``error`` (a ValueError subclass) with one line naming the
    file (and the line, for syntax errors)."""
    path = Path(path)
    data = read_limited(path, error, what, MAX_TOML_BYTES)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: {what} is not UTF-8 text (byte {exc.start})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: {exc}") from None
    except RecursionError:
        raise error(f"{path}: {what} nests deeper than the limit of {MAX_DEPTH}") from None
    if _depth(doc) > MAX_DEPTH:
        raise error(f"{path}: {what} nests deeper than the limit of {MAX_DEPTH}")
    return doc, text


def names_a_file(path, exists=False):
    """Whether ``path`` is a file (a regular or special one; ``exists``: anything) on disk, so
    that a FIFO given as a file is refused as one (:func:`read_limited`), not read as a name.  A name the file system cannot
    hold (too long, say) names none: the caller then treats it as a name, and refuses it as one
    in one line, instead of an ``OSError``."""
    try:
        return Path(path).exists() if exists else (Path(path).is_file() or bool(special_file(path)))
    except (OSError, ValueError):  # ENAMETOOLONG; a NUL byte in the name
        return False


def builtin_or_file(spec, builtin_dir, error, what):
    """The path of the document ``spec`` names: a file (``.toml``, or any that exists), else
    the built-in ``<spec>.toml`` of ``builtin_dir``; ``error`` (one line) for a missing file or
    an unknown name, with the built-in names and the closest one."""
    from pneumaroll.naming import did_you_mean
    path = Path(spec)
    if path.suffix == ".toml" or names_a_file(path, exists=True):
        if not names_a_file(path):
            raise error(f"{what} file {str(path)!r:.200} does not exist")
        return path
    builtin = builtin_dir / f"{spec}.toml"
    if not names_a_file(builtin):
        names = sorted(p.stem for p in builtin_dir.glob("*.toml"))
        raise error(f"unknown {what} {str(spec)!r} (built-in: {', '.join(names)})"
                    f"{did_you_mean(str(spec), names)}")
    return builtin

