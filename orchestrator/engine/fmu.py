"""A thin typed layer over fmpy's FMI 2.0 Co-Simulation calls.

:class:`FMUInstance` extracts an FMU once, resolves variable names to value references, and
exposes vector get/set with preallocated ctypes buffers (one FMI call per direction per step),
so that the master loop costs little more than the FMI exchange itself.  Every failing call
raises :class:`FMUError`, which carries the FMU, the function, the FMI status, the simulation
time and the FMU's last log message.  FMU log messages go to the ``logging`` logger
``pneumaroll.fmu.<instance>``.
"""
from __future__ import annotations

import atexit
import ctypes
import logging
import re
import shutil
import tempfile
import threading
import zipfile
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Integer,
                       fmi2Real, fmi2ValueReference)

from pneumaroll.naming import did_you_mean
from pneumaroll.errors import PneumarollError

STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")

_libc = ctypes.CDLL(None)
_calloc = fmi2CallbackAllocateMemoryTYPE(("calloc", _libc))
_free = fmi2CallbackFreeMemoryTYPE(("free", _libc))


class FMUError(PneumarollError, RuntimeError):
    """An FMI call failed or an FMU cannot be used.

    Attributes
    ----------
    fmu : str
        Instance name.
    function : str
        The FMI function (``fmi2DoStep`` ...) or the check that failed.
    status : str
        FMI status name (``"error"``, ``"discard"`` ...), or ``"invalid"`` for a refused file.
    time : float or None
        Simulation time of the failing call.
    reason : str
        The FMU's last logged message, or why the file was refused.
    """

    def __init__(self, fmu, function, status, time=None, reason=""):
        self.fmu, self.function, self.status, self.time, self.reason = fmu, function, status, time, reason
        at = f" at t = {time:.6g} s" if time is not None else ""
        why = f": {reason}" if reason else ""
        super().__init__(f"FMU {fmu!r}: {function} returned {status}{at}{why}")


def file_checksum(path):
    """SHA-256 of a file, hex (the caches' own digest, :func:`pneumaroll.verified_cache.digest_of`)."""
    from pneumaroll.verified_cache import digest_of
    return digest_of(path)


_EXTRACTED = {}
_EXTRACT_LOCK = threading.Lock()

MAX_UNPACKED_BYTES = 1 << 30
"""An FMU that would unpack to more than this (1 GiB) is refused (a zip bomb guard)."""
MAX_ENTRIES = 20000


def check_archive(path, max_unpacked_bytes=MAX_UNPACKED_BYTES):
    """Refuse an FMU archive that is not a zip, has unsafe entry names (absolute paths, ``..``,
    drive letters, symbolic links) or unpacks to more than ``max_unpacked_bytes``."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, ValueError, EOFError,
            NotImplementedError) as exc:
        raise FMUError(path.stem, "open", "invalid", reason=f"{str(path)!r} is not a zip archive ({exc})") from None
    if len(infos) > MAX_ENTRIES:
        raise FMUError(path.stem, "open", "invalid", reason=f"{path.name} has {len(infos)} entries (limit {MAX_ENTRIES})")
    total = 0
    for info in infos:
        name = info.filename
        parts = name.replace("\\", "/").split("/")
        if (name.startswith(("/", "\\")) or ".." in parts or (len(name) > 1 and name[1] == ":")
                or (info.external_attr >> 16) & 0o170000 == 0o120000):
            raise FMUError(path.stem, "open", "invalid", reason=f"{path.name} has an unsafe entry name {name!r}")
        total += info.file_size
    if total > max_unpacked_bytes:
        raise FMUError(path.stem, "open", "invalid",
                       reason=f"{path.name} unpacks to {total} bytes, more than the limit of {max_unpacked_bytes}")
    if "modelDescription.xml" not in {i.filename for i in infos}:
        raise FMUError(path.stem, "open", "invalid", reason=f"{path.name} has no modelDescription.xml")


def _problem(exc):
    """The first line of an fmpy/lxml complaint, for a one-line message."""
    text = str(exc).strip()
    lines = [ln.strip(" -") for ln in text.splitlines() if ln.strip(" -")]
    if len(lines) > 1 and lines[0].endswith(":"):
        return f"{lines[0]} {lines[1]}"
    return lines[0] if lines else type(exc).__name__


def describe_problem(target):
    """Why an extracted FMU cannot be run as an FMI 2.0 or 3.0 Co-Simulation FMU here, or None.

    Checked in the order a user can act on: well-formed XML, FMI version, Co-Simulation
    support, a binary for this platform; the schema validation by fmpy comes after.
    """
    import xml.etree.ElementTree as ET

    from fmpy import platform, platform_tuple, sharedLibraryExtension
    try:
        root = ET.parse(Path(target) / "modelDescription.xml").getroot()
    except ET.ParseError as exc:
        return f"its modelDescription.xml is not well-formed XML ({exc})"
    version = root.get("fmiVersion")
    if version not in ("2.0", "3.0"):
        return (f"it is an FMI {version or '(no version)'} FMU; pneumaroll runs FMI 2.0 and "
                "3.0 Co-Simulation FMUs")
    if version == "3.0":
        platform = platform_tuple  # FMI 3.0 names the binary folders x86_64-linux ...
    cs = root.find("CoSimulation")
    if cs is None:
        other = "a Model Exchange interface only" if root.find("ModelExchange") is not None else "no interface"
        return f"it has {other}; pneumaroll needs Co-Simulation"
    identifier = cs.get("modelIdentifier", "")
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,199}", identifier):
        # FMI 2.0 makes it a C identifier; here it also names the binary to load, and a name
        # such as "../../x" would load a library from outside the FMU.
        return (f"its modelIdentifier {identifier[:60]!r} is not a C identifier (FMI "
                "requires one)")
    binary = Path(target) / "binaries" / platform / f"{identifier}{sharedLibraryExtension}"
    if not binary.is_file():
        have = sorted(p.name for p in (Path(target) / "binaries").glob("*") if p.is_dir())
        return (f"it has no binary for this platform (FMI {version}: {platform}/{identifier}"
                f"{sharedLibraryExtension}; it has {', '.join(have) or 'none'})")
    return None


def extract_once(path, max_unpacked_bytes=MAX_UNPACKED_BYTES):
    """Extract an FMU to a temporary folder once per process and checksum; returns
    ``(unzip_dir, model_description, checksum)``.

    The archive is checked first (:func:`check_archive`), the extracted model description
    next (:func:`describe_problem`, then fmpy's schema validation): a file that fails raises
    :class:`FMUError` naming the file and the problem, and its folder is removed at once.
    The folder is named ``pneumaroll-<stem>-<pid>-*`` so that a later process can remove it
    should this one be killed (:mod:`..records.temp_folders`).
    """
    from fmpy.model_description import ValidationError

    from ..inputs.tomlfile import special_file
    from ..records.temp_folders import make_temp_dir
    path = Path(path)
    if special_file(path):  # refused unopened: opening a FIFO waits for a writer forever
        raise FMUError(path.stem, "open", "invalid",
                       reason=f"FMU file {str(path)!r} is a {special_file(path)}, not a regular file")
    if not path.is_file():
        raise FMUError(path.stem, "open", "invalid", reason=f"FMU file {str(path)!r} not found")
    try:
        checksum = file_checksum(path)
    except OSError as exc:
        raise FMUError(path.stem, "open", "invalid", reason=f"cannot read {str(path)!r}: {exc.strerror}") from None
    with _EXTRACT_LOCK:
        if checksum not in _EXTRACTED:
            check_archive(path, max_unpacked_bytes)
            try:
                target = str(make_temp_dir(path.stem))
            except OSError as exc:
                raise FMUError(path.stem, "open", "invalid", reason=(
                    f"{str(path)!r} cannot be extracted: the temporary folder "
                    f"{tempfile.gettempdir()!r} is not writable ({exc.strerror or exc})")) from None
            try:
                extract(str(path), unzipdir=target)
                problem = describe_problem(target)
                if problem is None:
                    md = read_model_description(target)
            except OSError as exc:
                # A full or read-only temporary folder is not the FMU's fault: say which.
                problem = (f"it cannot be extracted into the temporary folder {target!r} "
                           f"({exc.strerror or exc})") if exc.errno is not None else \
                    f"it is not a readable FMU ({_problem(exc)})"
            except (zipfile.BadZipFile, ValueError, KeyError, SyntaxError,
                    ValidationError) as exc:
                problem = f"it is not a readable FMU ({_problem(exc)})"
            except BaseException:
                shutil.rmtree(target, ignore_errors=True)
                raise
            if problem is not None:
                shutil.rmtree(target, ignore_errors=True)
                raise FMUError(path.stem, "open", "invalid", reason=f"{str(path)!r}: {problem}")
            if not _EXTRACTED:
                # Extracted FMUs live in /tmp; without this every process left its copies.
                atexit.register(cleanup_extracted)
            _EXTRACTED[checksum] = (target, md, checksum)
        return _EXTRACTED[checksum]


def cleanup_extracted():
    with _EXTRACT_LOCK:
        for target, _, _ in _EXTRACTED.values():
            shutil.rmtree(target, ignore_errors=True)
        _EXTRACTED.clear()


class RealPort:
    """A fixed list of Real variables read or written with one FMI call (its arguments built
    once: the value references, their count as a ``size_t``, the value buffer)."""

    def __init__(self, instance, names):
        self.instance = instance
        self.names = list(names)
        vrs = [instance.vr(n) for n in self.names]
        self.n = len(vrs)
        self.vr = (fmi2ValueReference * self.n)(*vrs)
        self.buffer = (fmi2Real * self.n)()
        self.count = ctypes.c_size_t(self.n)


class DerivativePort(RealPort):
    """Real variables with a derivative order each, set (or read) with one FMI call of
    ``fmi2SetRealInputDerivatives`` (``fmi2GetRealOutputDerivatives``)."""

    def __init__(self, instance, names, orders):
        super().__init__(instance, names)
        self.order = (fmi2Integer * self.n)(*[int(k) for k in orders])


class RawFunctions:
    """The FMI functions of an FMU's shared library as ctypes callables, by name.

    fmpy gives them their ``argtypes`` and ``restype`` on the library's own function objects
    (``getattr(dll, name)``, which ctypes caches per name) in every version from the lower bound
    of ``pyproject.toml`` on; its ``_functions`` table, private, exists only from 0.3.26.  So
    these are the very callables fmpy's wrappers use, reached through its public ``dll``.
    """

    def __init__(self, dll):
        self.dll = dll

    def __getitem__(self, name):
        function = getattr(self.dll, name)
        if function.argtypes is None:  # fmpy did not declare it: calling it would be unsafe
            raise KeyError(f"{name}: fmpy did not declare its argument types")
        return function


def unconverted(function):
    """The C function behind a ctypes callable of fmpy's, called without argument
    conversion: each argument must already be its C type (``c_void_p``, ``c_size_t``,
    ``c_double``, ctypes arrays).  The per-step calls of a run go through it: ctypes' checks
    of declared argument types cost about half of such a call (0.3 of 0.55 us measured)."""
    address = ctypes.cast(function, ctypes.c_void_p).value
    call = ctypes.CFUNCTYPE(function.restype)(address)
    call.argtypes = None  # any arguments, passed as the C objects they are
    return call


class FMUInstance:
    """One instantiated FMI 2.0 Co-Simulation FMU.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    name : str
        Instance name (also the signal prefix, e.g. ``"truck"``).
    logger : logging.Logger, optional
        Where the FMU's log messages go (default ``pneumaroll.fmu.<name>``).
    """

    FMI_VERSION = "2.0"
    """The ``fmiVersion`` this class runs (a subclass runs another)."""
    PREFIX = "fmi2"
    """The prefix of this version's FMI function names."""
    STATE = "FMUstate"
    """How this version spells the FMU state in its function names (``fmi2GetFMUstate``)."""

    def __init__(self, path, name, logger=None, debug_logging=False):
        self._open(path, name, logger, debug_logging)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self._slave = self._load(FMU2Slave, self.md.guid)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._callbacks.allocateMemory = _calloc
        self._callbacks.freeMemory = _free
        try:
            # Logging stays on so that an FMU's reasons for an error reach the user; routine
            # (status ok) messages only show at DEBUG level unless debug_logging is set.
            self._slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception:  # fmpy raises a bare Exception when fmi2Instantiate returns NULL
            raise FMUError(name, "fmi2Instantiate", "error",
                           reason=self.last_message or "failed to instantiate (is numpy installed?)") from None
        self._c = self._slave.component
        # fmpy's wrappers raise a bare status exception; call the ctypes functions directly
        # (same argtypes) and turn statuses into FMUError with the FMU's own reason.
        self._raw = RawFunctions(self._slave.dll)
        self._doStep = self._raw["fmi2DoStep"]
        self._setReal = self._raw["fmi2SetReal"]
        self._getReal = self._raw["fmi2GetReal"]
        self._bind_step_calls()

    def _bind_step_calls(self):
        """The calls of every communication step, bound once without argument conversion
        (:func:`unconverted`), and their fixed arguments as C objects."""
        self._handle = ctypes.c_void_p(self._c)
        self._set_fast = unconverted(self._setReal)
        self._get_fast = unconverted(self._getReal)
        self._step_fast = unconverted(self._doStep)
        self._step_h = ctypes.c_double(0.0)  # the last step size given, reused while it holds
        self._true = ctypes.c_int(1)
        self._derivatives_fast = None  # bound at its first use: not every FMU has it

    def _open(self, path, name, logger, debug_logging):
        """What every FMI version does first: the file extracted, its model description
        checked to be this class's version, the logging and life-cycle flags."""
        self.path = Path(path)
        self.name = name
        self.debug_logging = debug_logging
        self.log = logger or logging.getLogger(f"pneumaroll.fmu.{name}")
        self.unzip_dir, self.md, self.checksum = extract_once(self.path)
        if self.md.fmiVersion != self.FMI_VERSION or self.md.coSimulation is None:
            raise FMUError(name, "check", "invalid", reason=f"{self.path} is not an FMI "
                           f"{self.FMI_VERSION} Co-Simulation FMU")
        self.last_message = ""
        self._reason = ""  # first discard/error/fatal message since the last checked call
        self.time = 0.0
        self._freed = False
        self._fatal = False
        self._initialised = False  # left initialisation mode: terminating is allowed
        self._errored = False      # a status worse than warning since: it may not be

    def _load(self, slave_class, token):
        """fmpy's slave of this FMU (its binary loaded, not yet instantiated)."""
        try:
            return slave_class(guid=token, unzipDirectory=self.unzip_dir,
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=self.name)
        except Exception as exc:  # fmpy raises a bare Exception for a binary it cannot load
            raise FMUError(self.name, "load", "invalid",
                           reason=f"{str(self.path)!r}: its binary cannot be loaded ({_problem(exc)})") from None

    @property
    def fatal(self):
        """Whether the FMU reported fmi2Fatal: only fmi2FreeInstance is allowed after it."""
        return self._fatal

    # ------------------------------------------------------------------ logging
    def _on_log(self, env, instance, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        self.last_message = text
        if status >= 2 and not self._reason and text.strip():
            # A Python traceback (pythonfmu logs one for an exception) ends with the exception.
            self._reason = text.strip().splitlines()[-1].strip()
        # Warnings reach the user as they come; an error's message travels in the FMUError
        # raised for the failing call (one line for the user), in full only with --debug.
        level = logging.WARNING if status == 1 else logging.DEBUG
        if level > logging.DEBUG or self.debug_logging:
            self.log.log(logging.ERROR if status > 1 else level, "%s", text)

    def _check(self, function, status):
        if status > 1:
            self._fatal = self._fatal or status == 4
            self._errored = True  # discard, error, fatal: terminating may be refused
            reason, self._reason = self._reason or self.last_message, ""
            raise FMUError(self.name, function, STATUS[status] if status < 6 else str(status),
                           self.time, reason)

    # ------------------------------------------------------------------ variables
    def vr(self, name):
        try:
            return self.variables[name].valueReference
        except KeyError:
            hint = did_you_mean(name, list(self.variables))
            raise FMUError(self.name, "lookup", "invalid", reason=f"no variable {name!r}{hint}") from None

    def port(self, names):
        return RealPort(self, names)

    @property
    def can_interpolate_inputs(self):
        """Whether the FMU takes input derivatives (``canInterpolateInputs``)."""
        return bool(self.md.coSimulation.canInterpolateInputs)

    def derivative_port(self, names, orders):
        """A :class:`DerivativePort`: ``names[i]`` with derivative order ``orders[i]``."""
        return DerivativePort(self, names, orders)

    def set_input_derivatives(self, port, values):
        """``fmi2SetRealInputDerivatives`` of ``port``'s inputs and orders: they hold for the
        next :meth:`do_step` only."""
        buf = port.buffer
        buf[:] = values  # a sequence of another length is a ValueError
        if self._derivatives_fast is None:
            self._derivatives_fast = unconverted(self._raw["fmi2SetRealInputDerivatives"])
        status = self._derivatives_fast(self._handle, port.vr, port.count, port.order, buf)
        if status:
            self._check("fmi2SetRealInputDerivatives", status)

    def get_output_derivatives(self, port):
        """``fmi2GetRealOutputDerivatives`` of ``port``'s outputs and orders."""
        self._check("fmi2GetRealOutputDerivatives",
                    self._raw["fmi2GetRealOutputDerivatives"](self._c, port.vr, port.n, port.order,
                                                               port.buffer))
        return port.buffer[:]

    def set(self, port, values):
        # One slice assignment (a C loop; a sequence of another length is a ValueError).
        buf = port.buffer
        buf[:] = values
        status = self._set_fast(self._handle, port.vr, port.count, buf)
        if status:
            self._check("fmi2SetReal", status)

    def get(self, port):
        buf = port.buffer
        status = self._get_fast(self._handle, port.vr, port.count, buf)
        if status:
            self._check("fmi2GetReal", status)
        return buf[:]

    def set_parameters(self, values):
        """Set start values by name (real or Boolean) before initialisation."""
        for name, value in values.items():
            var = self.variables.get(name)
            if var is None:
                self.vr(name)  # raises with a suggestion
            if var.causality not in ("parameter", "input"):
                raise FMUError(self.name, "set parameter", "invalid", reason=f"{name!r} is not a parameter")
            if var.type == "Boolean":
                self._set_boolean(var, bool(value))
            else:
                self._set_real(name, var, float(value))

    def _set_boolean(self, var, value):
        from fmpy.fmi2 import fmi2Boolean
        vr = (fmi2ValueReference * 1)(var.valueReference)
        self._check("fmi2SetBoolean", self._raw["fmi2SetBoolean"](self._c, vr, 1, (fmi2Boolean * 1)(value)))

    def _set_real(self, name, var, value):
        vr = (fmi2ValueReference * 1)(var.valueReference)
        self._check("fmi2SetReal", self._setReal(self._c, vr, 1, (fmi2Real * 1)(value)))

    # ------------------------------------------------------------------ life cycle
    def setup(self, start_time=0.0, stop_time=None, parameters=None):
        """setupExperiment, parameters, then enter initialisation mode."""
        self.time = start_time
        self._check("fmi2SetupExperiment", self._raw["fmi2SetupExperiment"](
            self._c, 0, 0.0, start_time, 1 if stop_time is not None else 0, stop_time or 0.0))
        if parameters:
            self.set_parameters(parameters)
        self._check("fmi2EnterInitializationMode", self._raw["fmi2EnterInitializationMode"](self._c))

    def exit_initialization(self):
        self._check(f"{self.PREFIX}ExitInitializationMode",
                    self._raw[f"{self.PREFIX}ExitInitializationMode"](self._c))
        self._initialised = True

    def do_step(self, t, h):
        self.time = t
        step_h = self._step_h
        if step_h.value != h:
            step_h.value = h
        status = self._step_fast(self._handle, ctypes.c_double(t), step_h, self._true)
        if status:
            self._check("fmi2DoStep", status)

    def reset(self):
        self._check(f"{self.PREFIX}Reset", self._raw[f"{self.PREFIX}Reset"](self._c))

    # ------------------------------------------------------------------ FMU state
    def get_state(self, state=None):
        """Save the FMU's state (``fmi2GetFMUstate``, ``fmi3GetFMUState``); pass a state from
        an earlier call to overwrite it in place instead of allocating a new one (pythonfmu
        0.7.0 then leaks the old one: free it and take a new one instead)."""
        state = ctypes.c_void_p() if state is None else state
        self._check(f"{self.PREFIX}Get{self.STATE}",
                    self._raw[f"{self.PREFIX}Get{self.STATE}"](self._c, ctypes.byref(state)))
        return state

    def set_state(self, state, time):
        """Restore a state saved by :meth:`get_state`, taken at simulation time ``time``."""
        self._check(f"{self.PREFIX}Set{self.STATE}",
                    self._raw[f"{self.PREFIX}Set{self.STATE}"](self._c, state))
        self.time = time

    def free_state(self, state):
        self._check(f"{self.PREFIX}Free{self.STATE}",
                    self._raw[f"{self.PREFIX}Free{self.STATE}"](self._c, ctypes.byref(state)))

    def free(self):
        if not self._freed:
            self._freed = True
            try:
                if not self._fatal:  # after a fatal status only freeing is allowed
                    status = self._raw[f"{self.PREFIX}Terminate"](self._c)
                    # Called as before in every state; a refusal is news only where FMI allows
                    # the call (after initialisation, no failed call since); freed all the same.
                    if status > 1 and self._initialised and not self._errored:
                        reason = self._reason or self.last_message
                        self.log.warning("%s: %sTerminate returned %s%s", self.name, self.PREFIX,
                                         STATUS[status] if status < len(STATUS) else status,
                                         f" ({reason})" if reason else "")
            finally:
                # pythonfmu 0.7.0 already released its Python objects when it reported the
                # fatal error and releases them again in fmi2FreeInstance (a double decref that
                # corrupts this interpreter's memory): after a fatal status the instance is
                # left allocated instead (a small, bounded leak).
                if not self._fatal:
                    self._raw[f"{self.PREFIX}FreeInstance"](self._c)
                # The shared library stays loaded: a Python FMU leaves objects in this
                # interpreter whose code lives in it (seen: a segfault at the next garbage
                # collection after an FMU raised, when the library had been unloaded).

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()

    def describe(self):
        """What produced this instance: path, checksum, model name, generation tool."""
        token = self.md.guid if self.FMI_VERSION == "2.0" else self.md.instantiationToken
        return {"path": str(self.path.resolve()), "sha256": self.checksum,
                "modelName": self.md.modelName, "guid": token,
                "fmiVersion": self.md.fmiVersion, "generationTool": self.md.generationTool}
