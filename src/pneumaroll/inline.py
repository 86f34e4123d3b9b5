"""Laws written once as statements: callable as functions and inlined into generated code.

Why: the generated network kernels (:mod:`pneumaroll.kernel`) evaluate the hose law, the
orifice flow function, the valve opening and the airspring pressure some dozens of times per
communication step.  In CPython a call with its argument tuple and its result tuple costs about
as much as such a law's arithmetic, so the kernels inline them; writing a law twice (a function
here, text in the generator there) would give two implementations of one equation.  A
:class:`Law` holds the statements once.  :attr:`Law.function` is compiled from them (what the
component classes and the tests call) and :meth:`Law.inline` writes the same
statements into generated source, transformed on their syntax tree (an
:class:`ast.NodeTransformer` renames the law's names and substitutes its arguments), so that
both perform the same floating-point operations in the same order: the same bits
(``tests/test_kernel.py``).

The statements may use their parameters, their results, local temporaries, the keywords, the
builtins and the names in :data:`GLOBALS`; they must assign every result on every path and not
return.  A statement ``a, b = other(...)`` that calls a law named in ``uses`` is itself
expanded in place when the law is inlined.

A law may also be a template with *pieces*: parameters that are called as statements
(``f, df = flows(p)``, ``settle(step)``) and stand for code that depends on the instance (the
junction solve of :mod:`pneumaroll.junction`, whose flows are one term per hose and valve of
the junction).  The compiled function takes a Python callable for each piece; inlining takes
a function that returns the piece's statements for the call's arguments and targets.
"""
from __future__ import annotations

import ast
import builtins
import copy
import math
import textwrap

GLOBALS = {"math": math}
"""Names a law's statements may use besides its own and the builtins."""


class _Rename(ast.NodeTransformer):
    """Rename a law's names: each parameter to its argument's expression, each result to its
    target, every other local to ``prefix + name``; globals and builtins stay."""

    def __init__(self, substitute, prefix, keep=()):
        self.substitute = substitute  # name -> ast.expr (arguments) or str (results)
        self.prefix = prefix
        self.keep = keep              # names of the laws called (expanded afterwards)

    def visit_Name(self, node):
        name = node.id
        if name in GLOBALS or name in self.keep or hasattr(builtins, name):
            return node
        new = self.substitute.get(name)
        if isinstance(new, ast.expr):
            if not isinstance(node.ctx, ast.Load):
                raise ValueError(f"a law may not assign its parameter {name!r}")
            return ast.copy_location(copy.deepcopy(new), node)
        return ast.copy_location(ast.Name(new or self.prefix + name, node.ctx), node)


def _is_simple(node):
    """A name, a (signed) number or an item ``name[number]`` (no law assigns to one):
    substituted as it is, not evaluated into a temporary."""
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        node = node.operand
    if isinstance(node, ast.Subscript):
        return isinstance(node.value, ast.Name) and isinstance(node.slice, ast.Constant)
    return isinstance(node, ast.Name) or (isinstance(node, ast.Constant)
                                          and isinstance(node.value, (int, float, bool)))


def _call(stmt):
    """``(call, target names)`` of a statement ``targets = name(args)`` or ``name(args)``;
    ``(None, [])`` for any other."""
    if isinstance(stmt, ast.Assign) and len(stmt.targets) == 1:
        value, target = stmt.value, stmt.targets[0]
        names = target.elts if isinstance(target, ast.Tuple) else [target]
    elif isinstance(stmt, ast.Expr):
        value, names = stmt.value, []
    else:
        return None, []
    if (isinstance(value, ast.Call) and isinstance(value.func, ast.Name) and not value.keywords
            and all(isinstance(n, ast.Name) for n in names)):
        return value, names
    return None, []


class Law:
    """One law: ``results = name(params)`` as plain statements.

    Parameters
    ----------
    name : str
        Function name.
    params, results : tuple of str
        Argument and result names (a single result is returned alone, several as a tuple).
    body : str
        The statements.
    doc : str
        Docstring of the compiled function.
    defaults : dict, optional
        Default values of trailing parameters of the compiled function.
    uses : tuple of Law, optional
        Laws the statements call (expanded in place when this law is inlined).
    pieces : tuple of str, optional
        Parameters called as statements (see the module docstring): inlined, each is given as
        ``expand(args, targets)``, the call's argument trees and its target names to the list
        of statements (syntax trees) that replace the call.
    """

    def __init__(self, name, params, results, body, doc, defaults=None, uses=(), pieces=()):
        self.name = name
        self.params = tuple(params)
        self.results = tuple(results)
        self.body = textwrap.dedent(body).strip("\n") + "\n"
        self.uses = {law.name: law for law in uses}
        self.pieces = tuple(pieces)
        if not set(self.pieces) <= set(self.params):
            raise ValueError(f"law {name}: its pieces must be parameters")
        if len({name[:2] for name in self.uses}) != len(self.uses):
            raise ValueError(f"law {name}: the laws it uses need distinct first two letters")
        self._tree = ast.parse(self.body).body
        ret = ", ".join(self.results)
        defaults = defaults or {}
        signature = ", ".join(f"{p}={defaults[p]!r}" if p in defaults else p for p in self.params)
        source = (f"def {name}({signature}):\n"
                  + textwrap.indent(self.body, "    ") + f"    return {ret}\n")
        namespace = dict(GLOBALS)
        namespace.update({law.name: law.function for law in uses})
        exec(compile(source, f"<law {name}>", "exec"), namespace)
        self.function = namespace[name]
        self.function.__doc__ = doc
        self.function.__module__ = __name__

    def statements(self, args, results, prefix):
        """The law's statements as syntax trees, renamed: ``args`` maps each parameter to an
        expression tree, ``results`` each result to the name that receives it, every other
        name becomes ``prefix + name``.  An argument that is not a name or a number is
        evaluated once, into a temporary, first."""
        out, substitute = [], {}
        for param in self.params:
            if param in self.pieces:
                continue
            expr = args[param]
            if _is_simple(expr):
                substitute[param] = expr
            else:
                temp = prefix + param
                out.append(ast.Assign([ast.Name(temp, ast.Store())], expr))
                substitute[param] = ast.Name(temp, ast.Load())
        for result in self.results:
            substitute[result] = results[result]
        rename = _Rename(substitute, prefix, keep=(*self.uses, *self.pieces))
        body = [rename.visit(copy.deepcopy(stmt)) for stmt in self._tree]
        pieces = {name: args[name] for name in self.pieces}
        return out + self._expand(body, prefix, pieces)

    def _expand(self, stmts, prefix, pieces):
        """Replace each ``targets = used_law(args)`` by that law's statements, and each call
        of a piece by the statements its expansion gives."""
        out = []
        for stmt in stmts:
            call, names = _call(stmt)
            if call is not None and call.func.id in pieces:
                out += pieces[call.func.id](call.args, [n.id for n in names])
                continue
            law = self.uses.get(call.func.id) if call is not None and names else None
            if law is not None:
                args = dict(zip(law.params, call.args))
                out += law.statements(args, {r: n.id for r, n in zip(law.results, names)},
                                      prefix=f"{prefix}{law.name[:2]}_")
                continue
            for field in ("body", "orelse"):
                if hasattr(stmt, field):
                    setattr(stmt, field, self._expand(getattr(stmt, field), prefix, pieces))
            out.append(stmt)
        return out

    def inline(self, write, args, results, prefix):
        """Write the statements into generated code through ``write(line)``.

        ``args`` maps each parameter to an expression (source text), or a piece to its
        expansion; ``results`` each result to the name that receives it; every other name of
        the body becomes ``prefix + name``.
        """
        trees = {p: args[p] if p in self.pieces else ast.parse(str(args[p]), mode="eval").body
                 for p in self.params}
        for stmt in self.statements(trees, results, prefix):
            for line in ast.unparse(ast.fix_missing_locations(stmt)).split("\n"):
                write(line)
