"""C source of a network plan's sub-step kernel, translated from the generated Python.

Why: a classical RK4 sub-step of the network costs 16-28 us in CPython and well under one in
C.  The physics is not written again for C: :mod:`pneumaroll.kernel_source` writes the kernels
as one syntax tree per function (:func:`~pneumaroll.kernel_source.function_parts`), the laws
(:class:`pneumaroll.inline.Law`) inlined into it, and this module translates that tree into C,
statement by statement, in the same order of floating-point operations.  A change to a law or
an emitter reaches the C kernel by the next generation.  The translator understands the subset
the generator writes (float and int arithmetic, ``**`` and ``math`` calls, ``abs``, ``min`` /
``max``, conditionals, ``for ... in range(n)`` with ``break`` / ``continue``, subscripts of
the argument lists, a list of floats with ``append``, ``None`` for a value not known yet) and
raises :class:`KernelTranslationError` at generation time on anything else: never a silent
fallback.

What the C kernel does differently, by design: ``None`` in a float variable is a NaN (the
generated code only ever compares such a variable with None before it reads it); a domain
error (the square root or polytropic power of a negative number, a division by zero) gives a
NaN or an infinity instead of a Python exception, which the stepper's state check after the
step reports as the same :class:`~pneumaroll.errors.PhysicsError`.  It is compiled without
floating-point contraction (no fused multiply-add), so that it rounds as the Python kernel
does; the two agree to the last bits (``tests/test_kernel_c.py``).

Entry points of the C source (``K``: the constants of :func:`constant_values`)::

    int  pr_substep(const double *K, const double *y, const double *x0, const double *v,
                    const double *acc, double off, double h, const double *arrivals,
                    double *pj, double *dpj, double *y_new, double *departures)
    int  pr_step(const double *K, double *y, const double *x0, const double *v,
                 const double *acc, double H, int n, double *pj, double *dpj)
    int  pr_derivatives(const double *K2, const double *y, const double *x, double *dy,
                        const double *arrivals, const double *guess)
    int  pr_evaluate(const double *Kr, const double *y, const double *x, double *dy,
                     const double *guess, double *p, double *sup, double *exh)
    int  pr_airsprings(const double *Ka, const double *y, const double *x, const double *v,
                       double *out)
    int  pr_outputs(const double *K3, const double *y, const double *x, const double *v,
                    const double *guess, double mass_in_transit, double *out)

``pr_substep`` is the generated ``substep`` (``arrivals`` NULL for None; returns 1 when it wrote
the departures, two per delayed hose); ``pr_step`` runs ``n`` sub-steps of ``H / n`` in place,
as :meth:`pneumaroll.stepper.PneumaticStepper.step` does with a fixed sub-step count;
``pr_derivatives`` is the generated ``rates`` without its work lists (``K2``: the constants
of ``constant_values(plan, K, "derivatives")``), which the monolithic reference integrates.
``pr_evaluate`` is ``rates`` with its work-list stores and no arrivals (``Kr``: kernel
``"rates"``): the pressures of the capacitive nodes into ``p``, each valve's supply and exhaust
flow into ``sup`` / ``exh`` (the other work lists stay in the call); ``pr_airsprings`` is the
generated ``airsprings`` (``Ka``: kernel ``"airsprings"``; ``v`` NULL: at rest), the four
forces and the four pressures.  ``pr_outputs`` (``K3``: kernel ``"outputs"``, the two arrays one
after the other) fills what :func:`pneumaroll.network.outputs` gives with ``full=True``, in the
order of the pneumatic interface table (:func:`output_order`): the forces and pressures of
``pr_airsprings``, the masses, the valves' net flows from ``pr_evaluate`` (not called without
valves, as ``outputs`` solves no junction then), the total air mass as ``math.fsum`` rounds it
(``pr_fsum``, the one helper written in C: a summation, no physics) plus ``mass_in_transit``
(the stepper's packets in transit), the tank's and the vent's totals.
"""
from __future__ import annotations

import ast
import functools
import hashlib
import math

from .errors import PneumarollError
from .layout import CORNERS
from .kernel_source import derivatives_function, function_parts, kernel_functions

__all__ = ["ABI_VERSION", "OUTPUT_KERNELS", "KernelTranslationError", "c_source", "compilable",
           "constant_values", "kernel_digest", "output_order", "substep_constants"]

ABI_VERSION = 4
"""Version of the entry points' signatures (part of :func:`kernel_digest`)."""


class KernelTranslationError(PneumarollError, ValueError):
    """The generated kernel holds a construct the C translator does not know."""


def compilable(plan):
    """Whether ``plan``'s kernels are plain arithmetic (translatable to C): not when they call
    back into Python, for the flows of a valve on a capacitive node.  (A radially compliant
    airspring's iteration is a law, :data:`~pneumaroll.airspring.COMPLIANT_PRESSURE_LAW`,
    inlined and translated like the others.)"""
    return not plan.cap_valves


def _parts(plan, name):
    if name == "derivatives":  # rates without the work lists' stores
        signature, emit = derivatives_function(plan)
        return signature, function_parts(emit)
    for signature, emit in kernel_functions(plan):
        if signature.split("(", 1)[0] == name:
            return signature, function_parts(emit)
    raise KeyError(name)


@functools.lru_cache(maxsize=64)
def substep_constants(plan, kernel="substep"):
    """``(names, expressions)``: the constants the C ``kernel`` (``"substep"``,
    ``"derivatives"``, ``"rates"``, ``"airsprings"`` or ``"outputs"``) reads, in the order of
    its array ``K``, and the expression of each in the mapping of
    :meth:`pneumaroll.network.PneumaticNetwork.kernel_constants` (source text).  The
    ``"outputs"`` array is those of :data:`OUTPUT_KERNELS` one after the other (a hoisted
    ``C_<n>`` is each kernel's own: the names may repeat, the expressions say what each is)."""
    if kernel == "outputs":
        parts = [substep_constants(plan, name) for name in OUTPUT_KERNELS]
        return (tuple(n for names, _ in parts for n in names),
                tuple(e for _, expressions in parts for e in expressions))
    _, (_, used, values) = _parts(plan, kernel)
    return tuple(used), tuple(values[n] for n in used)


@functools.lru_cache(maxsize=64)
def _constants_code(plan, kernel):
    _, expressions = substep_constants(plan, kernel)
    return compile("(" + "".join(f"{e}, " for e in expressions) + ")", "<constants>", "eval")


def constant_values(plan, K, kernel="substep"):
    """The array ``K`` of the C ``kernel`` for the parameter mapping ``K``: each hoisted
    expression evaluated by Python, as the Python kernel module's ``make`` does (same bits)."""
    return [float(value)
            for value in eval(_constants_code(plan, kernel), {"K": K, "__builtins__": {}})]  # noqa: S307


@functools.lru_cache(maxsize=32)
def _constants_tuple(plan, kernel):
    """Python source of the tuple of ``kernel``'s constants in the mapping ``K``: carried by
    the library (``pr_constants``), so that binding it needs no code generation."""
    _, expressions = substep_constants(plan, kernel)
    return "(" + "".join(f"{e}, " for e in expressions) + ")"


def _c_string(text):
    if not text.isascii():
        raise KernelTranslationError("C kernel: a constant's expression is not ASCII")
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def constant_values_from(text, K):
    """The constants of a library's ``pr_constants`` text for the parameter mapping ``K``."""
    return [float(v) for v in eval(_compiled_tuple(text), {"K": K, "__builtins__": {}})]  # noqa: S307


@functools.lru_cache(maxsize=128)
def _compiled_tuple(text):
    return compile(text, "<kernel constants>", "eval")


@functools.lru_cache(maxsize=32)
def kernel_digest(plan):
    """Digest of ``plan``'s C source (and the ABI): the name of its compiled library."""
    text = f"{ABI_VERSION}\n{c_source(plan)}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ------------------------------------------------------------------------ the translator
_MATH = {"sqrt": "sqrt", "exp": "exp", "log": "log", "pow": "pow", "copysign": "copysign",
         "fabs": "fabs", "sin": "sin", "cos": "cos", "tan": "tan", "atan": "atan",
         "atan2": "atan2", "floor": "floor", "ceil": "ceil", "tanh": "tanh"}
"""``math`` functions and their C names (same libm results for float arguments)."""

_BINOP = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/"}
_CMP = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}
_AUG = {ast.Add: "+=", ast.Sub: "-=", ast.Mult: "*="}

# Types of values: "bool", "int", "double", "opt" (a double or None), "none", "list" (of
# doubles), and the arguments' "array" (a double *), "nullable" (a double * or NULL).
_NUMERIC = ("bool", "int", "double")


def _fail(node, why):
    where = f" (line {node.lineno})" if getattr(node, "lineno", None) else ""
    text = ast.unparse(node) if isinstance(node, ast.AST) else str(node)
    raise KernelTranslationError(f"C kernel: {why}{where}: {text[:120]}")


def _double(value):
    if not math.isfinite(value):
        raise KernelTranslationError(f"C kernel: cannot write {value!r} as a C constant")
    text = repr(float(value))
    return f"({text})" if text.startswith("-") else text


def _join(a, b):
    if a == b:
        return a
    pair = {a, b}
    if pair <= {"bool", "int"}:
        return "int"
    if pair <= {"bool", "int", "double"}:
        return "double"
    if pair <= {"double", "opt", "none", "int"}:
        return "opt"
    raise KernelTranslationError(f"C kernel: a variable holds both {a} and {b} values")


class _Translator:
    """One generated function to one C function body."""

    def __init__(self, args, constants, lists_out, returns_into=None):
        self.args = dict(args)            # name -> "array" / "nullable" / "double"
        self.constants = set(constants)   # K_... and C_... names: doubles
        self.lists_out = dict(lists_out)  # list name assigned once -> C array it fills
        self.returns_into = returns_into  # C array a ``return [a, b, ...]`` fills, or None
        self.types = {}
        self.list_sizes = {}
        self.lines = []
        self.depth = 1

    # ------------------------------------------------------------------ types
    def infer(self, body):
        """Types of every local, joined over all assignments until nothing changes."""
        for _ in range(20):
            before = dict(self.types)
            for node in ast.walk(ast.Module(body=body, type_ignores=[])):
                self._infer_node(node)
            if self.types == before:
                return
        raise KernelTranslationError("C kernel: the locals' types do not settle")

    def _set(self, name, kind):
        # The generated code reuses the name of an argument list for a float once the list
        # has been read (``x0``): a subscript reads the argument, a name the local.
        if self.args.get(name) == "double" or name in self.constants:
            _fail(ast.Name(name), "assignment to an argument or constant")
        old = self.types.get(name)
        self.types[name] = kind if old is None else _join(old, kind)

    def _infer_node(self, node):
        if isinstance(node, ast.Assign):
            if len(node.targets) != 1:
                _fail(node, "chained assignment")
            self._infer_target(node.targets[0], node.value)
        elif isinstance(node, ast.AugAssign):
            if isinstance(node.target, ast.Name):
                self._set(node.target.id, _join(self.types.get(node.target.id, "int"),
                                                self._type_or(node.value, "double")))
        elif isinstance(node, ast.For):
            if isinstance(node.target, ast.Name):
                self._set(node.target.id, "int")

    def _infer_target(self, target, value):
        if isinstance(target, ast.Name):
            if isinstance(value, ast.List):
                if target.id not in self.lists_out:
                    self._set(target.id, "list")
                    self.list_sizes[target.id] = max(self.list_sizes.get(target.id, 0),
                                                     len(value.elts))
                return
            self._set(target.id, self._type_or(value, None))
        elif isinstance(target, ast.Tuple):
            for t, v in zip(target.elts, self._tuple_values(target, value)):
                if not isinstance(t, ast.Name):
                    _fail(target, "tuple assignment to a non-name")
                self._set(t.id, self._type_or(v, None))

    def _tuple_values(self, target, value):
        """The value expressions of a tuple assignment, per target (both branches' of a
        conditional tuple)."""
        n = len(target.elts)
        if isinstance(value, ast.Tuple) and len(value.elts) == n:
            return value.elts
        if (isinstance(value, ast.IfExp) and isinstance(value.body, ast.Tuple)
                and isinstance(value.orelse, ast.Tuple)
                and len(value.body.elts) == len(value.orelse.elts) == n):
            return [ast.IfExp(value.test, a, b) for a, b in zip(value.body.elts, value.orelse.elts)]
        _fail(value, "a tuple assignment needs a tuple (or a conditional of tuples)")

    def _type_or(self, node, default):
        try:
            return self.expr(node)[1]
        except _NotYet:
            if default is None:
                return "double"  # settles on a later pass
            return default

    # ------------------------------------------------------------------ expressions
    def name_type(self, name, node, subscripted=False):
        if name in self.constants:
            return "double"
        if name in self.args and (subscripted or name not in self.types):
            return self.args[name]
        if name in self.types:
            return self.types[name]
        raise _NotYet(node)

    def expr(self, node):
        """``(C text, type)`` of an expression."""
        if isinstance(node, ast.Constant):
            value = node.value
            if value is None:
                return "NAN", "none"
            if isinstance(value, bool):
                return ("1" if value else "0"), "bool"
            if isinstance(value, int):
                return str(value), "int"
            if isinstance(value, float):
                return _double(value), "double"
            _fail(node, "a constant that is not a number")
        if isinstance(node, ast.Name):
            kind = self.name_type(node.id, node)
            if kind in ("array", "nullable"):
                return _arg_name(node.id), kind
            return (_c_name(node.id) if node.id in self.types else node.id), kind
        if isinstance(node, ast.BinOp):
            return self._binop(node)
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                text, kind = self.expr(node.operand)
                self._numeric(node, kind)
                return f"(-{text})", ("int" if kind == "bool" else "double" if kind == "opt" else kind)
            if isinstance(node.op, ast.Not):
                return f"(!{self.test(node.operand)})", "bool"
            if isinstance(node.op, ast.UAdd):
                return self.expr(node.operand)
            _fail(node, "an unknown unary operator")
        if isinstance(node, ast.Compare):
            return self.test(node), "bool"
        if isinstance(node, ast.IfExp):
            a, ta = self.expr(node.body)
            b, tb = self.expr(node.orelse)
            kind = _join(ta, tb)
            if kind not in _NUMERIC + ("opt",):
                _fail(node, "a conditional value that is not a number or None")
            return f"({self.test(node.test)} ? {a} : {b})", kind
        if isinstance(node, ast.Subscript):
            return self._subscript(node)
        if isinstance(node, ast.Call):
            return self._call(node)
        _fail(node, "an expression the translator does not know")

    def _numeric(self, node, kind):
        # An optional float is read only where the generated code has ruled None out.
        if kind not in _NUMERIC + ("opt",):
            _fail(node, f"arithmetic on a {kind} value")

    def _binop(self, node):
        a, ta = self.expr(node.left)
        b, tb = self.expr(node.right)
        self._numeric(node, ta)
        self._numeric(node, tb)
        if isinstance(node.op, ast.Pow):
            return f"pow({a}, {b})", "double"
        op = _BINOP.get(type(node.op))
        if op is None:
            _fail(node, "an operator the translator does not know")
        if op == "/":
            return f"((double){a} / {b})", "double"
        kind = "int" if {ta, tb} <= {"int", "bool"} else "double"
        return f"({a} {op} {b})", kind

    def _subscript(self, node):
        if not isinstance(node.value, ast.Name):
            _fail(node, "a subscript of an expression")
        index, kind = self.expr(node.slice)
        if kind not in ("int", "bool"):
            _fail(node, "a subscript that is not an integer")
        name = node.value.id
        kind = self.name_type(name, node, subscripted=True)
        if kind not in ("array", "nullable", "list"):
            _fail(node, f"a subscript of a {kind} value")
        return f"{_arg_name(name) if kind != 'list' else _c_name(name)}[{index}]", "double"

    def _call(self, node):
        if node.keywords:
            _fail(node, "a call with keywords")
        func, args = node.func, node.args
        if (isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name)
                and func.value.id == "math" and func.attr in _MATH):
            texts = [self._double_arg(a) for a in args]
            return f"{_MATH[func.attr]}({', '.join(texts)})", "double"
        if isinstance(func, ast.Name) and func.id == "abs" and len(args) == 1:
            text, kind = self.expr(args[0])
            self._numeric(node, kind)
            if kind in ("int", "bool"):
                return f"abs({text})", "int"
            return f"fabs({text})", "double"
        if isinstance(func, ast.Name) and func.id in ("min", "max"):
            return self._min_max(node, func.id, args)
        _fail(node, "a call the translator does not know (a Python callback has no C form)")

    def _double_arg(self, node):
        text, kind = self.expr(node)
        self._numeric(node, kind)
        return f"(double){text}" if kind in ("int", "bool") else text

    def _min_max(self, node, which, args):
        """Python's ``min(a, b)`` is ``b if b < a else a`` (the first of equals, NaN kept
        where it stands); of a list, the same over its items in order."""
        cmp = "<" if which == "min" else ">"
        if len(args) == 1:
            name = args[0].id if isinstance(args[0], ast.Name) else None
            if name is None or self.types.get(name) != "list":
                _fail(node, f"{which} of something other than a list or two numbers")
            return f"pr_{which}_list({_c_name(name)}, {_c_name(name)}_n)", "double"
        if len(args) != 2:
            _fail(node, f"{which} of more than two numbers")
        (a, ta), (b, tb) = self.expr(args[0]), self.expr(args[1])
        self._numeric(node, ta)
        self._numeric(node, tb)
        kind = "int" if {ta, tb} <= {"int", "bool"} else "double"
        return f"pr_{which}_{'d' if kind == 'double' else 'i'}({a}, {b})", kind

    def test(self, node):
        """C text of ``node`` as the condition of an ``if`` (Python's truth value)."""
        if isinstance(node, ast.BoolOp):
            op = " && " if isinstance(node.op, ast.And) else " || "
            return "(" + op.join(self.test(v) for v in node.values) + ")"
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
            return f"(!{self.test(node.operand)})"
        if isinstance(node, ast.Compare):
            return self._compare(node)
        text, kind = self.expr(node)
        if kind in ("bool", "int"):
            return f"({text})"
        if kind == "double":
            return f"({text} != 0.0)"
        if kind == "list":
            return f"({text}_n != 0)"
        if kind == "opt":
            return f"(!isnan({text}) && {text} != 0.0)"
        _fail(node, f"the truth of a {kind} value")

    def _compare(self, node):
        parts, left = [], node.left
        for op, right in zip(node.ops, node.comparators):
            if isinstance(op, (ast.Is, ast.IsNot)):
                parts.append(self._is_none(node, left, right, isinstance(op, ast.Is)))
            else:
                cop = _CMP.get(type(op))
                if cop is None:
                    _fail(node, "a comparison the translator does not know")
                (a, ta), (b, tb) = self.expr(left), self.expr(right)
                self._numeric(node, ta)
                self._numeric(node, tb)
                parts.append(f"({a} {cop} {b})")
            left = right
        return parts[0] if len(parts) == 1 else "(" + " && ".join(parts) + ")"

    def _is_none(self, node, left, right, positive):
        if not (isinstance(right, ast.Constant) and right.value is None):
            _fail(node, "'is' with something other than None")
        text, kind = self.expr(left)
        if kind == "nullable":
            cond = f"({text} == NULL)"
        elif kind in ("opt", "none"):
            cond = f"(isnan({text}))"
        elif kind in _NUMERIC:
            cond = "0"  # never None
        else:
            _fail(node, f"'is None' of a {kind} value")
        return cond if positive else f"(!{cond})"

    # ------------------------------------------------------------------ statements
    def w(self, line):
        self.lines.append("    " * self.depth + line)

    def block(self, body):
        for stmt in body:
            self.stmt(stmt)

    def stmt(self, node):
        if isinstance(node, ast.Assign):
            self._assign(node.targets[0], node.value)
        elif isinstance(node, ast.AugAssign):
            op = _AUG.get(type(node.op))
            if op is None:
                _fail(node, "an augmented assignment the translator does not know")
            target = self._store_target(node.target)
            value, kind = self.expr(node.value)
            self._numeric(node, kind)
            self.w(f"{target} {op} {value};")
        elif isinstance(node, ast.If):
            self.w(f"if {self.test(node.test)} {{")
            self._nested(node.body)
            if node.orelse:
                self.w("} else {")
                self._nested(node.orelse)
            self.w("}")
        elif isinstance(node, ast.For):
            self._for(node)
        elif isinstance(node, ast.Break):
            self.w("break;")
        elif isinstance(node, ast.Continue):
            self.w("continue;")
        elif isinstance(node, ast.Pass):
            pass
        elif isinstance(node, ast.Expr):
            self._append(node)
        elif isinstance(node, ast.Return):
            self.returns(node)
        else:
            _fail(node, "a statement the translator does not know")

    def _nested(self, body):
        self.depth += 1
        self.block(body)
        self.depth -= 1

    def _for(self, node):
        it = node.iter
        if (node.orelse or not isinstance(node.target, ast.Name)
                or not (isinstance(it, ast.Call) and isinstance(it.func, ast.Name)
                        and it.func.id == "range" and len(it.args) == 1)):
            _fail(node, "a loop other than 'for name in range(n)'")
        count, kind = self.expr(it.args[0])
        if kind != "int":
            _fail(node, "a loop over a range that is not an integer")
        var = node.target.id
        self.w(f"for ({var} = 0; {var} < {count}; {var}++) {{")
        self._nested(node.body)
        self.w("}")

    def _append(self, node):
        call = node.value
        if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute)
                and call.func.attr == "append" and isinstance(call.func.value, ast.Name)
                and self.types.get(call.func.value.id) == "list" and len(call.args) == 1):
            _fail(node, "an expression statement other than list.append(x)")
        name = call.func.value.id
        self.list_sizes[name] = self.list_sizes.get(name, 0) + 1
        value = self._double_arg(call.args[0])
        self.w(f"{_c_name(name)}[{_c_name(name)}_n++] = {value};")

    def _store_target(self, target):
        if isinstance(target, ast.Name):
            if target.id not in self.types:
                _fail(target, "assignment to an unknown name")
            return _c_name(target.id)
        if isinstance(target, ast.Subscript):
            text, _ = self._subscript(target)
            kind = self.name_type(target.value.id, target, subscripted=True)
            if kind != "array":
                _fail(target, "assignment into something other than an argument array")
            return text
        _fail(target, "an assignment target the translator does not know")

    def _assign(self, target, value):
        if isinstance(target, ast.Tuple):
            values = self._tuple_values(target, value)
            texts = [self.expr(v)[0] for v in values]
            self.w("{")
            temps = []
            for t, text in zip(target.elts, texts):  # all values first, as Python does
                temp = f"tmp_{len(temps)}"
                temps.append(temp)
                self.w(f"const int {temp} = {text};" if self.types[t.id] in ("int", "bool")
                       else f"const double {temp} = {text};")
            for t, temp in zip(target.elts, temps):
                self.w(f"{_c_name(t.id)} = {temp};")
            self.w("}")
            return
        if isinstance(value, ast.List):
            if not isinstance(target, ast.Name):
                _fail(target, "a list stored into a subscript")
            out = self.lists_out.get(target.id)
            for i, item in enumerate(value.elts):
                text = self._double_arg(item)
                self.w(f"{out or _c_name(target.id)}[{i}] = {text};")
            if not out:
                self.w(f"{_c_name(target.id)}_n = {len(value.elts)};")
            return
        text, kind = self.expr(value)
        if kind not in _NUMERIC + ("none", "opt"):
            _fail(value, f"assignment of a {kind} value")
        self.w(f"{self._store_target(target)} = {text};")

    def returns(self, node):
        """``return new, None`` or ``return new, ((a, b), ...)``: the departures into
        ``departures``, the result says whether there are any; with ``returns_into``,
        ``return [a, b, ...]``: the values into that array."""
        value = node.value
        if self.returns_into is not None:
            if not isinstance(value, ast.List):
                _fail(node, "a return other than a list of numbers")
            for i, item in enumerate(value.elts):
                self.w(f"{self.returns_into}[{i}] = {self._double_arg(item)};")
            self.w("return 0;")
            return
        if not (isinstance(value, ast.Tuple) and len(value.elts) == 2
                and isinstance(value.elts[0], ast.Name)
                and value.elts[0].id in self.lists_out):
            _fail(node, "a return other than (new state, departures)")
        dep = value.elts[1]
        if isinstance(dep, ast.Constant) and dep.value is None:
            self.w("return 0;")
            return
        if not isinstance(dep, ast.Tuple):
            _fail(node, "departures that are not a tuple of pairs")
        k = 0
        for pair in dep.elts:
            if not (isinstance(pair, ast.Tuple) and len(pair.elts) == 2):
                _fail(node, "departures that are not a tuple of pairs")
            for item in pair.elts:
                self.w(f"departures[{k}] = {self._double_arg(item)};")
                k += 1
        self.w("return 1;")

    def declarations(self):
        out = []
        for py_name in sorted(self.types):
            kind, name = self.types[py_name], _c_name(py_name)
            if kind == "list":
                size = max(1, self.list_sizes.get(name, 0))
                out.append(f"    double {name}[{size}]; int {name}_n = 0;")
            elif kind in ("int", "bool"):
                out.append(f"    int {name} = 0;")
            elif kind in ("opt", "none"):
                out.append(f"    double {name} = NAN;")
            else:
                out.append(f"    double {name} = 0.0;")
        return out


_C_RESERVED = frozenset("""
    auto break case char const continue default do double else enum extern float for goto if
    inline int long register restrict return short signed sizeof static struct switch typedef
    union unsigned void volatile while y0 y1 yn j0 j1 jn abs fabs pow sqrt exp log sin cos tan
    atan atan2 floor ceil tanh copysign isnan NAN NULL K h off H n
    """.split())
"""Names a generated local may not keep in C (keywords, the C library's, the arguments')."""


def _arg_name(name):
    """The C name of an argument list (a generated local may reuse its Python name)."""
    return f"arg_{name}"


def _c_name(name):
    """The C name of a generated local: its own, or with ``_v`` when C reserves it."""
    if name in _C_RESERVED or name.startswith("pr_") or name.startswith("tmp_"):
        return f"{name}_v"
    return name


class _NotYet(Exception):
    """A name whose type is not known yet (inference runs again)."""


_SUBSTEP_ARGS = {"y": "array", "x0": "array", "v": "array", "acc": "array", "off": "double",
                 "h": "double", "arrivals": "nullable", "pj": "array", "dpj": "array"}

_PRELUDE = """\
/* Generated by pneumaroll.kernel_c from the kernels of pneumaroll.kernel_source: do not edit. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

#if defined(_WIN32)
#define PR_EXPORT __declspec(dllexport)
#else
#define PR_EXPORT __attribute__((visibility("default")))
#endif

static inline double pr_min_d(double a, double b) { return b < a ? b : a; }
static inline double pr_max_d(double a, double b) { return b > a ? b : a; }
static inline int pr_min_i(int a, int b) { return b < a ? b : a; }
static inline int pr_max_i(int a, int b) { return b > a ? b : a; }
static inline double pr_min_list(const double *a, int n) {
    double m = a[0]; for (int i = 1; i < n; i++) { if (a[i] < m) m = a[i]; } return m;
}
static inline double pr_max_list(const double *a, int n) {
    double m = a[0]; for (int i = 1; i < n; i++) { if (a[i] > m) m = a[i]; } return m;
}
"""


def _translated(tree, used, args, lists_out=(), returns_into=None):
    """The lines of one generated function's C body: its constants unpacked from ``K``, its
    locals declared, its statements translated."""
    tr = _Translator(args, used, dict(lists_out), returns_into)
    tr.infer(tree.body)
    tr.block(tree.body)
    unpack = [f"    const double {name} = K[{i}];" for i, name in enumerate(used)]
    return unpack + tr.declarations(), tr.lines


def _check_parameters(signature, expected):
    """The generated function's parameters are those the C entry point was written for."""
    name, rest = signature.split("(", 1)
    params = [p.split("=", 1)[0] for p in rest.rstrip(")").split(", ")]
    if params != list(expected):
        raise KernelTranslationError(f"C kernel: {name}{tuple(params)} is not the signature "
                                     f"the C entry point was written for")


def _substep_c(plan):
    """The C function ``pr_substep`` translated from the generated ``substep``."""
    signature, (tree, used, _) = _parts(plan, "substep")
    _check_parameters(signature, _SUBSTEP_ARGS)
    if not tree.body or not isinstance(tree.body[-1], ast.Return):
        raise KernelTranslationError("C kernel: substep does not end with a return")
    head, lines = _translated(tree, used, _SUBSTEP_ARGS, {"new": "y_new"})
    signature = ("PR_EXPORT int pr_substep(const double *K, const double *arg_y, "
                 "const double *arg_x0, const double *arg_v, const double *arg_acc, double off, "
                 "double h, const double *arg_arrivals, double *arg_pj, double *arg_dpj, "
                 "double *y_new, double *departures)")
    body = head + ["    (void)departures; (void)arg_arrivals;"] + lines
    return "\n".join([signature, "{"] + body + ["}"])


_RATES_ARGS = {"y": "array", "x": "array", "dy": "array", "arrivals": "nullable",
               "guess": "nullable"}


def _derivatives_c(plan):
    """``pr_derivatives``: the generated ``rates`` without the work lists (``dy`` written;
    ``arrivals`` and ``guess`` NULL for None), translated as the sub-step is."""
    _, (tree, used, _) = _parts(plan, "derivatives")
    head, lines = _translated(tree, used, _RATES_ARGS)
    signature = ("PR_EXPORT int pr_derivatives(const double *K, const double *arg_y, "
                 "const double *arg_x, double *arg_dy, const double *arg_arrivals, "
                 "const double *arg_guess)")
    body = head + ["    (void)arg_arrivals; (void)arg_guess;"] + lines + ["    return 0;"]
    return "\n".join([signature, "{"] + body + ["}"])


_WORK_LISTS_OUT = {"P": "p", "SUP": "sup", "EXH": "exh"}
"""The work lists of ``rates`` that ``pr_evaluate`` hands back (Python list -> C argument):
the capacitive nodes' pressures, each valve's supply and exhaust flow."""


def _scratch_lists(plan):
    """The other work lists ``rates`` writes, and their lengths: C arrays of the call."""
    n_v = plan.n_valves
    lists = {"PJ": len(plan.junctions), "HQ": len(plan.hoses), "SIN": n_v, "SOUT": n_v,
             "SENSED": n_v}
    lists.update({f"dep{k}": 2 for k in plan.delayed_hoses})
    return lists


def _evaluate_c(plan):
    """``pr_evaluate``: the generated ``rates`` with its work-list stores, no arrivals; the
    pressures, supply and exhaust flows into ``p`` (one per capacitive node), ``sup`` and
    ``exh`` (one per valve), the derivatives into ``dy``, ``guess`` NULL for None."""
    signature, (tree, used, _) = _parts(plan, "rates")
    _check_parameters(signature, _RATES_ARGS)
    scratch = _scratch_lists(plan)
    args = dict(_RATES_ARGS, **{name: "array" for name in (*_WORK_LISTS_OUT, *scratch)})
    head, lines = _translated(tree, used, args)
    signature = ("PR_EXPORT int pr_evaluate(const double *K, const double *arg_y, "
                 "const double *arg_x, double *arg_dy, const double *arg_guess, double *p, "
                 "double *sup, double *exh)")
    lists = ["    const double *arg_arrivals = NULL;"]
    lists += [f"    double *{_arg_name(name)} = {c};" for name, c in _WORK_LISTS_OUT.items()]
    lists += [f"    double {_arg_name(name)}[{max(1, n)}];" for name, n in scratch.items()]
    body = head + lists + ["    (void)arg_guess;"] + lines + ["    return 0;"]
    return "\n".join([signature, "{"] + body + ["}"])


_AIRSPRINGS_ARGS = {"y": "array", "x": "array", "v": "nullable"}


def _airsprings_c(plan):
    """``pr_airsprings``: the generated ``airsprings``, the four forces (air and end stops at
    the compression rates ``v``, NULL: at rest) and the four pressures into ``out``."""
    signature, (tree, used, _) = _parts(plan, "airsprings")
    _check_parameters(signature, _AIRSPRINGS_ARGS)
    head, lines = _translated(tree, used, _AIRSPRINGS_ARGS, returns_into="out")
    signature = ("PR_EXPORT int pr_airsprings(const double *K, const double *arg_y, "
                 "const double *arg_x, const double *arg_v, double *out)")
    return "\n".join([signature, "{"] + head + lines + ["}"])


OUTPUT_KERNELS = ("rates", "airsprings")
"""The generated kernels ``pr_outputs`` calls, in the order their constants follow each other
in its array ``K`` (``pr_evaluate``'s, then ``pr_airsprings``')."""

_FSUM = """\
/* Python's math.fsum (CPython's msum: exact partials, the sum correctly rounded, half-even
 * across partials), so that the total air mass has the Python output's bits.  A NaN or an
 * infinity among the items gives their plain IEEE sum (where Python raises for inf - inf or
 * an intermediate overflow).  partials: room for n doubles. */
static double pr_fsum(const double *a, int n, double *partials)
{
    int count = 0;
    double special = 0.0, lo = 0.0;
    for (int k = 0; k < n; k++) {
        double x = a[k];
        const double item = x;
        int i = 0;
        for (int j = 0; j < count; j++) {
            double y = partials[j];
            if (fabs(x) < fabs(y)) { const double t = x; x = y; y = t; }
            const double hi = x + y;
            lo = y - (hi - x);
            if (lo != 0.0) partials[i++] = lo;
            x = hi;
        }
        count = i;
        if (x != 0.0) {
            if (!isfinite(x)) { special += isfinite(item) ? x : item; count = 0; }
            else partials[count++] = x;
        }
    }
    if (special != 0.0) return special;  /* also NaN */
    double hi = 0.0;
    if (count > 0) {
        hi = partials[--count];
        while (count > 0) {
            const double x = hi, y = partials[--count];
            hi = x + y;
            lo = y - (hi - x);
            if (lo != 0.0) break;
        }
        if (count > 0 && ((lo < 0.0 && partials[count - 1] < 0.0)
                          || (lo > 0.0 && partials[count - 1] > 0.0))) {
            const double y = lo * 2.0, x = hi + y;
            if (y == x - hi) hi = x;
        }
    }
    return hi;
}
"""


def fsum_c(name):
    """The kernel's ``pr_fsum`` (CPython's ``math.fsum``) as a C function of another name, for
    C that sums as Python does outside the kernel (:data:`pneumaroll.tracing.FSUM_C_NAME`)."""
    return _FSUM.replace("static double pr_fsum(", f"static double {name}(", 1)


def _plan_layout(plan):
    """The layout of ``plan`` as far as its interface table reads it (the elements' names,
    connections, sensors); its name, the lengths and the volumes, which no interface row
    reads, are placeholders (the layout's name is data the C source never holds)."""
    from .layout import SOURCES, Hose, Layout, Node, Valve
    from .plan import NodeKind
    names = {NodeKind.CAPACITIVE: plan.cap_names, NodeKind.JUNCTION: plan.junction_names,
             NodeKind.SOURCE: SOURCES}

    def end(e):
        return names[e.kind][e.index]
    nodes = [Node(n, "airspring") if i < 4 else Node(n, "volume", 1.0)
             for i, n in enumerate(plan.cap_names)]
    nodes += [Node(n, "junction") for n in plan.junction_names]
    hoses = [Hose(plan.hose_names[h.index], end(h.a), end(h.b), 1.0) for h in plan.hoses]
    valves = [Valve(plan.valve_names[v.index], end(v.port), tuple(CORNERS[s] for s in v.sensors))
              for v in plan.valves]
    return Layout("plan", nodes, hoses, valves)


def output_order(plan):
    """The names of the values ``pr_outputs`` writes, in order: the outputs of the plan's
    pneumatic interface table (:func:`pneumaroll.network.output_names`)."""
    from .interface import pneumatic_interface
    return tuple(pneumatic_interface(_plan_layout(plan)).output_names)


def _output_sources(plan):
    """Each pneumatic output by its interface name: the C expression ``pr_outputs`` fills it
    with, as :func:`pneumaroll.network.outputs` computes it with ``full=True``."""
    sources = {}
    for i, corner in enumerate(CORNERS):
        sources[f"F_{corner}"] = f"spring[{i}]"
        sources[f"p_{corner}"] = f"spring[{4 + i}]"
        sources[f"m_{corner}"] = f"y[{i}]"
    for k, name in enumerate(plan.valve_names):
        sources[f"mdot_{name}"] = f"sup[{k}] - exh[{k}]"
    sources["m_total"] = f"pr_fsum(y, {plan.n_cap}, partials) + mass_in_transit"
    sources["m_tank_used"] = f"y[{plan.i_tank}]"
    sources["m_vented"] = f"y[{plan.i_vent}]"
    return sources


def _outputs_c(plan):
    """``pr_outputs``: the outputs of :func:`pneumaroll.network.outputs` (``full=True``) in
    the order of the interface table, from ``pr_airsprings`` (forces, pressures) and, where
    there are valves, ``pr_evaluate`` (the valves' net flows)."""
    sources = _output_sources(plan)
    missing = [name for name in output_order(plan) if name not in sources]
    if missing:
        raise KernelTranslationError(f"C kernel: the pneumatic output {missing[0]!r} of the "
                                     "interface table has no C source")
    n_rates = len(substep_constants(plan, OUTPUT_KERNELS[0])[0])
    n_v, n = plan.n_valves, max(1, plan.n_valves)
    lines = [f"    double spring[8], dy[{plan.n_state}], p[{max(1, plan.n_cap)}], sup[{n}], "
             f"exh[{n}], partials[{max(1, plan.n_cap)}];",
             f"    pr_airsprings(K + {n_rates}, y, x, v, spring);"]
    if n_v:  # no valves, no flows: the forces alone, without a junction solve
        lines.append("    pr_evaluate(K, y, x, dy, guess, p, sup, exh);")
    lines += [f"    out[{k}] = {sources[name]};" for k, name in enumerate(output_order(plan))]
    signature = ("PR_EXPORT int pr_outputs(const double *K, const double *y, const double *x, "
                 "const double *v, const double *guess, double mass_in_transit, double *out)")
    return "\n".join([signature, "{"] + lines + ["    (void)dy; (void)guess;", "    return 0;",
                                                 "}"])


def _step_c(plan):
    """``pr_step``: ``n`` sub-steps of ``H / n`` from ``off = i h`` without transport delay,
    the state updated in place (the loop of the stepper's fixed sub-steps)."""
    n_state = plan.n_state
    return f"""\
PR_EXPORT int pr_step(const double *K, double *y, const double *x0, const double *v,
                      const double *acc, double H, int n, double *pj, double *dpj)
{{
    double y_new[{n_state}];
    const double h = H / (double)n;
    for (int i = 0; i < n; i++) {{
        pr_substep(K, y, x0, v, acc, (double)i * h, h, NULL, pj, dpj, y_new, NULL);
        for (int k = 0; k < {n_state}; k++) y[k] = y_new[k];
    }}
    return 0;
}}

PR_EXPORT const char *pr_constants(int kernel)
{{
    return kernel == 0 ? {_c_string(_constants_tuple(plan, "substep"))}
         : kernel == 1 ? {_c_string(_constants_tuple(plan, "derivatives"))}
                       : {_c_string(_constants_tuple(plan, "outputs"))};
}}

PR_EXPORT int pr_abi_version(void) {{ return {ABI_VERSION}; }}
PR_EXPORT int pr_state_size(void) {{ return {n_state}; }}
PR_EXPORT int pr_constant_count(void) {{ return {len(substep_constants(plan)[0])}; }}
PR_EXPORT int pr_derivatives_constant_count(void) {{ return {len(substep_constants(plan, "derivatives")[0])}; }}
PR_EXPORT int pr_outputs_constant_count(void) {{ return {len(substep_constants(plan, "outputs")[0])}; }}
PR_EXPORT int pr_output_count(void) {{ return {len(output_order(plan))}; }}
"""


@functools.lru_cache(maxsize=32)
def c_source(plan):
    """The C source of ``plan``'s compiled kernel (see the module's docstring).  Raises
    :class:`KernelTranslationError` for a plan whose kernels are not :func:`compilable` or
    hold a construct the translator does not know."""
    if not compilable(plan):
        raise KernelTranslationError(
            f"C kernel: the plan of layout {plan.layout!r} calls back into Python "
            "(a valve on a capacitive node)")
    return "\n".join([_PRELUDE, _FSUM, _substep_c(plan), "", _derivatives_c(plan), "",
                      _evaluate_c(plan), "", _airsprings_c(plan), "", _outputs_c(plan), "",
                      _step_c(plan)])


def law_c_function(law, pointers=False):
    """One :class:`~pneumaroll.inline.Law` as a C function, translated as the kernels are (the
    same operations in the same order as :attr:`Law.function`): ``static double
    <name>(double params...)`` for a law of one result, or with ``pointers`` ``static void
    <name>(double params..., double *results...)``."""
    if len(law.results) != 1 and not pointers:
        raise KernelTranslationError(f"C law {law.name}: {len(law.results)} results need "
                                     "pointers=True")
    args = {f"arg_{p}": "double" for p in law.params}
    results = {r: f"result_{r}" for r in law.results}
    tree = law.statements({p: ast.Name(f"arg_{p}", ast.Load()) for p in law.params}, results,
                          prefix="")
    tr = _Translator(args, (), {})
    tr.infer(tree)
    tr.block(tree)
    params = [f"double arg_{p}" for p in law.params]
    if pointers:
        head = f"static void {law.name}({', '.join(params + [f'double *out_{r}' for r in law.results])})"
        tail = [f"    *out_{r} = result_{r};" for r in law.results]
    else:
        head = f"static double {law.name}({', '.join(params)})"
        tail = [f"    return result_{law.results[0]};"]
    return "\n".join([head, "{"] + tr.declarations() + tr.lines + tail + ["}"])
