"""Generate C from the Python physics by running it on traced numbers.

Why: a native FMU computes, from the parameters a host sets, the same derived values the Python
model computes (the truck's matrices, a network's kernel constants).  Writing those formulas
again in C would give two implementations of each equation.  Instead the Python code runs once
at build time on :class:`Traced` numbers: each carries its value for the parameter set given
(the build's start values) and the expression that computed it from the parameters.  The
expressions become straight-line C (:func:`c_function`), one statement per operation in the
order Python performed them, numpy's matrix products included (they run on object arrays).

A branch on a traced number (a comparison, ``if x:``, ``min``) is taken as its value says and
recorded as a :class:`Guard`: the generated C evaluates every guard first and refuses a
parameter set that would take another path, naming the guard's reason (a parameter check's
rule, or the source line of a structural choice), so the generated code is never used where
the Python would have computed something else.

Only arithmetic (``+ - * / **``, negation, ``abs``), comparisons and the functions of
:data:`FUNCTIONS` (through the ``math`` and ``numpy`` names of the traced modules,
:func:`tracing`) are followed; anything that needs the number itself (``float(x)``) raises
:class:`TracingError` at build time: never a silent constant.
"""
from __future__ import annotations

import ast
import contextlib
import functools
import linecache
import math
import sys
import types
from dataclasses import dataclass

import numpy as np

from .errors import PneumarollError

__all__ = ["FUNCTIONS", "Guard", "Trace", "Traced", "TracingError", "c_function", "tracing"]


class TracingError(PneumarollError, TypeError):
    """The traced code needed a traced number's value outside the operations followed."""


FUNCTIONS = {"sqrt": math.sqrt, "exp": math.exp, "log": math.log, "sin": math.sin,
             "cos": math.cos, "tan": math.tan, "atan": math.atan, "fabs": math.fabs}
"""The functions a traced expression may call, by their C name (``<math.h>``)."""

_BINARY = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b,
           "/": lambda a, b: a / b, "pow": lambda a, b: a ** b}
_COMPARE = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b,
            ">=": lambda a, b: a >= b, "==": lambda a, b: a == b, "!=": lambda a, b: a != b}


@dataclass(frozen=True)
class Guard:
    """A branch the trace took: ``left op right`` was ``taken``; ``reason`` says what it
    checks (a parameter rule, or where the code branched)."""

    op: str
    left: object
    right: object
    taken: bool
    reason: str


class Trace:
    """The record of one traced computation: its nodes (operations) and its guards."""

    def __init__(self):
        self.nodes = []   # (op, operands): operands are node ids (int) or Python numbers
        self.guards = []
        self.parameters = []
        self._reasons = []

    def parameter(self, name, value):
        """A traced number standing for parameter ``name`` (``P[i]`` in the C)."""
        self.parameters.append(name)
        return self._node(("param", len(self.parameters) - 1), float(value))

    def _node(self, op, value):
        self.nodes.append(op)
        return Traced(self, len(self.nodes) - 1, value)

    @contextlib.contextmanager
    def reason(self, text):
        """Guards recorded inside carry ``text`` as their reason (a check's own words)."""
        self._reasons.append(text)
        try:
            yield
        finally:
            self._reasons.pop()

    def _guard(self, op, left, right, taken):
        if self._reasons:
            why = self._reasons[-1]
        else:
            why = _caller_line()
        self.guards.append(Guard(op, _operand(left), _operand(right), bool(taken), why))


def _caller_line():
    """Why the first frame outside this module branched: the message of the error it raises
    on the other path (``if bad: raise ParameterError("...")``), else ``file:line: source``."""
    frame = sys._getframe(1)
    while frame and frame.f_code.co_filename == __file__:
        frame = frame.f_back
    if frame is None:
        return "a branch of the traced code"
    filename, line = frame.f_code.co_filename, frame.f_lineno
    message = _raised_message(filename, line)
    if message:
        return message
    text = linecache.getline(filename, line).strip()
    return f"{filename.rsplit('/', 1)[-1]}:{line}: {text}"


@functools.lru_cache(maxsize=64)
def _branches(filename):
    """``{line: message}`` of each ``if`` in ``filename`` whose body raises an error with a
    message written in the code (an f-string's fields shown as ``...``)."""
    try:
        tree = ast.parse(linecache.getline(filename, 1) and "".join(linecache.getlines(filename)))
    except SyntaxError:
        return {}
    found = {}
    for node in ast.walk(tree):
        if not (isinstance(node, ast.If) and node.body and isinstance(node.body[0], ast.Raise)):
            continue
        call = node.body[0].exc
        if isinstance(call, ast.Call) and call.args:
            text = _literal_text(call.args[0])
            if text:
                for line in range(node.test.lineno, node.test.end_lineno + 1):
                    found[line] = text
    return found


def _literal_text(node):
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.JoinedStr):
        return "".join(v.value if isinstance(v, ast.Constant) else "..." for v in node.values)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        left, right = _literal_text(node.left), _literal_text(node.right)
        return left + right if left and right else None
    return None


def _raised_message(filename, line):
    return _branches(filename).get(line)


def _operand(x):
    if isinstance(x, Traced):
        return x.id
    if isinstance(x, (bool, int, float, np.floating, np.integer)):
        return float(x)
    raise TracingError(f"a traced number met a {type(x).__name__}")


def _value(x):
    return x.value if isinstance(x, Traced) else x


class Traced:
    """A number and the expression that computed it (module docstring)."""

    __slots__ = ("trace", "id", "value")

    def __init__(self, trace, node, value):
        self.trace, self.id, self.value = trace, node, value

    # ---------------------------------------------------------------- arithmetic
    def _binary(self, op, other, swapped=False):
        if not isinstance(other, (Traced, int, float, np.floating, np.integer)):
            return NotImplemented
        a, b = (other, self) if swapped else (self, other)
        folded = _fold(op, a, b)
        if folded is not None:
            return folded
        value = _BINARY[op](_value(a), _value(b))
        return self.trace._node((op, _operand(a), _operand(b)), value)

    def __add__(self, o): return self._binary("+", o)
    def __radd__(self, o): return self._binary("+", o, True)
    def __sub__(self, o): return self._binary("-", o)
    def __rsub__(self, o): return self._binary("-", o, True)
    def __mul__(self, o): return self._binary("*", o)
    def __rmul__(self, o): return self._binary("*", o, True)
    def __truediv__(self, o): return self._binary("/", o)
    def __rtruediv__(self, o): return self._binary("/", o, True)
    def __pow__(self, o): return self._binary("pow", o)
    def __rpow__(self, o): return self._binary("pow", o, True)

    def __neg__(self):
        return self.trace._node(("neg", self.id), -self.value)

    def __pos__(self):
        return self

    def __abs__(self):
        return self.trace._node(("call", "fabs", self.id), abs(self.value))

    # numpy's ufuncs on object arrays call these methods
    def sqrt(self): return call("sqrt", self)
    def exp(self): return call("exp", self)
    def log(self): return call("log", self)

    # ---------------------------------------------------------------- branches
    def _compare(self, op, other):
        taken = _COMPARE[op](self.value, _value(other))
        self.trace._guard(op, self, other, taken)
        return taken

    def __lt__(self, o): return self._compare("<", o)
    def __le__(self, o): return self._compare("<=", o)
    def __gt__(self, o): return self._compare(">", o)
    def __ge__(self, o): return self._compare(">=", o)
    def __eq__(self, o): return self._compare("==", o)
    def __ne__(self, o): return self._compare("!=", o)
    __hash__ = None

    def __bool__(self):
        return self._compare("!=", 0.0)

    def __float__(self):
        raise TracingError("the traced code needs a traced number's value "
                           f"({_caller_line()})")

    __index__ = __int__ = __float__

    def __repr__(self):
        return f"Traced(node {self.id}, value {self.value!r})"


def _is_number(x, value):
    return not isinstance(x, Traced) and x == value


def _fold(op, a, b):
    """The result of an operation with a plain 0 or 1 that needs no node (the traced code's
    matrices are mostly zeros: ``0 * x`` and ``x + 0`` would fill the C with dead terms).
    Exact for the finite values parameters have; None where nothing folds."""
    if op == "*":
        if _is_number(a, 0) or _is_number(b, 0):
            return 0.0
        if _is_number(a, 1):
            return b
        if _is_number(b, 1):
            return a
    elif op == "+":
        if _is_number(a, 0):
            return b
        if _is_number(b, 0):
            return a
    elif op == "-":
        if _is_number(b, 0):
            return a
        if _is_number(a, 0) and isinstance(b, Traced):
            return -b
    elif op == "/":
        if _is_number(b, 1):
            return a
        if _is_number(a, 0):
            return 0.0
    return None


def call(name, x):
    """``name(x)`` (one of :data:`FUNCTIONS`) on a traced or plain number."""
    if not isinstance(x, Traced):
        return FUNCTIONS[name](x)
    return x.trace._node(("call", name, x.id), FUNCTIONS[name](x.value))


# ------------------------------------------------------------------ traced modules
def _math_module():
    module = types.ModuleType("traced_math")
    module.__dict__.update({k: v for k, v in vars(math).items() if not k.startswith("_")})
    for name in FUNCTIONS:
        if name != "fabs":
            setattr(module, name, lambda x, _name=name: call(_name, x))
    module.fabs = lambda x: call("fabs", x)
    module.isfinite = lambda x: True if isinstance(x, Traced) else math.isfinite(x)
    module.fsum = fsum
    return module


FSUM_C_NAME = "trace_fsum"
"""The C function a traced ``math.fsum`` calls, ``double trace_fsum(const double *a, int n,
double *partials)``: whoever writes the C of a trace with such a sum defines it before
(:func:`pneumaroll.kernel_c.fsum_c`, the correctly rounded sum of CPython)."""


def fsum(values):
    """``math.fsum`` of traced or plain numbers: one node whose C calls
    :data:`FSUM_C_NAME`."""
    values = list(values)
    traced = next((v for v in values if isinstance(v, Traced)), None)
    if traced is None:
        return math.fsum(values)
    return traced.trace._node(("fsum",) + tuple(_operand(v) for v in values),
                              math.fsum(_value(v) for v in values))


def _numpy_module():
    """numpy, with the array constructors making object arrays (a traced number cannot be
    stored in a float array) of plain floats."""
    module = types.ModuleType("traced_numpy")
    module.__dict__.update({k: getattr(np, k) for k in dir(np) if not k.startswith("__")})

    def zeros(shape, dtype=None):
        return np.full(shape, 0.0, dtype=object)

    def eye(n, dtype=None):
        out = zeros((n, n))
        for i in range(n):
            out[i, i] = 1.0
        return out

    def array(values, dtype=None, copy=True):
        return np.array(values, dtype=object)

    def diag(v, k=0):
        v = np.asarray(v, dtype=object)
        if v.ndim == 2:
            return np.diag(v, k)
        out = zeros((len(v) + abs(k),) * 2)
        for i, x in enumerate(v):
            out[i + max(-k, 0), i + max(k, 0)] = x
        return out

    module.zeros, module.eye, module.array, module.asarray, module.diag = (
        zeros, eye, array, lambda v, dtype=None: np.asarray(v, dtype=object), diag)
    module.sqrt = lambda x: _elementwise("sqrt", x)
    module.isfinite = lambda x: True if isinstance(x, Traced) else np.isfinite(x)
    module.linalg = types.ModuleType("traced_linalg")
    module.linalg.__dict__.update({k: getattr(np.linalg, k) for k in dir(np.linalg)
                                   if not k.startswith("__")})
    module.linalg.inv = _inverse
    return module


def _inverse(M):
    """``numpy.linalg.inv`` of a matrix of traced numbers: Gauss-Jordan elimination without
    row exchanges (a pivot choice would be a branch on the numbers), so only for the
    matrices that need none, the symmetric positive definite ones (mass matrices); a zero
    pivot is a guard.  Its rounding is not LAPACK's (a few units of the last place)."""
    M = np.asarray(M, dtype=object)
    if not any(isinstance(x, Traced) for x in M.ravel()):
        return np.linalg.inv(M.astype(float))
    n = M.shape[0]
    work = np.concatenate([M, np.eye(n, dtype=float).astype(object)], axis=1)
    for k in range(n):
        pivot = work[k, k]
        if isinstance(pivot, Traced):
            with pivot.trace.reason("the inverted matrix (a mass matrix) must have nonzero "
                                    "pivots: a unit's mass or inertia is not positive"):
                pivot != 0.0
        work[k] = work[k] / pivot
        for i in range(n):
            if i != k:
                work[i] = work[i] - work[i, k] * work[k]
    return work[:, n:]


def _elementwise(name, x):
    if isinstance(x, np.ndarray):
        return np.vectorize(lambda v: call(name, v), otypes=[object])(x)
    return call(name, x)


@contextlib.contextmanager
def tracing(*modules):
    """Run the physics of ``modules`` on traced numbers: their ``math`` and ``np`` names are
    the traced versions for the duration (restored afterwards, also on an error)."""
    replacements = {"math": _math_module(), "np": _numpy_module()}
    saved = []
    for module in modules:
        for name, replacement in replacements.items():
            if name in vars(module):
                saved.append((module, name, vars(module)[name]))
                setattr(module, name, replacement)
    try:
        yield
    finally:
        for module, name, original in reversed(saved):
            setattr(module, name, original)


# ------------------------------------------------------------------ C
def _c_number(x):
    if math.isinf(x) or math.isnan(x):
        raise TracingError(f"a traced expression holds the constant {x!r}")
    text = repr(float(x))
    return text if ("e" in text or "." in text) else text + ".0"


def _c_operand(x):
    return f"t{x}" if isinstance(x, int) and not isinstance(x, bool) else _c_number(x)


def _c_expression(op):
    kind = op[0]
    if kind == "param":
        return f"P[{op[1]}]"
    if kind == "neg":
        return f"-{_c_operand(op[1])}"
    if kind == "call":
        return f"{op[1]}({_c_operand(op[2])})"
    if kind == "pow":
        return f"pow({_c_operand(op[1])}, {_c_operand(op[2])})"
    if kind == "fsum":
        n = len(op) - 1
        items = ", ".join(_c_operand(x) for x in op[1:])
        return f"{FSUM_C_NAME}((const double[{n}]){{{items}}}, {n}, (double[{n}]){{0.0}})"
    return f"{_c_operand(op[1])} {kind} {_c_operand(op[2])}"


def _needed(trace, roots):
    """The node ids the roots depend on, in the order they were computed."""
    needed, stack = set(), [r for r in roots if isinstance(r, int)]
    while stack:
        node = stack.pop()
        if node in needed:
            continue
        needed.add(node)
        stack.extend(x for x in trace.nodes[node][1:] if isinstance(x, int)
                     and not isinstance(x, bool) and trace.nodes[node][0] != "param")
    return sorted(needed)


def _operand_ids(values):
    return [v.id for v in values if isinstance(v, Traced)]


def c_function(trace, name, outputs, guards=True):
    """The C function ``int name(const double *P, double *out)``: ``out[k]`` is the value
    of ``outputs[k]`` (traced or plain numbers) for the parameters ``P`` (the order of
    :attr:`Trace.parameters`).  It returns 0, or ``1 + k`` when guard ``k`` of the trace
    (:attr:`Trace.guards`) does not hold for ``P``, before writing anything."""
    kept = trace.guards if guards else []
    roots = _operand_ids(outputs) + [x for g in kept for x in (g.left, g.right)
                                     if isinstance(x, int)]
    lines = [f"static int {name}(const double *P, double *out)", "{"]
    guard_nodes = {x for g in kept for x in (g.left, g.right) if isinstance(x, int)}
    emitted = set()
    order = _needed(trace, roots)
    # The guards' operands first, so a refused set stops before the rest is computed.
    first = [n for n in order if n in _needed(trace, list(guard_nodes))]
    for group in (first, [n for n in order if n not in set(first)]):
        for node in group:
            lines.append(f"    const double t{node} = {_c_expression(trace.nodes[node])};")
            emitted.add(node)
        if group is first:
            for k, g in enumerate(kept):
                test = f"{_c_operand(g.left)} {g.op} {_c_operand(g.right)}"
                lines.append(f"    if ({'!' if g.taken else ''}({test})) return {k + 1};")
    for k, value in enumerate(outputs):
        lines.append(f"    out[{k}] = {_c_operand(value.id if isinstance(value, Traced) else float(value))};")
    lines += ["    return 0;", "}"]
    return "\n".join(lines)
