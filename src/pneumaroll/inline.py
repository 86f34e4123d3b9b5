"""Small laws written once as statements: callable as functions and inlined by generated code.

Why: the generated network kernels (:mod:`pneumaroll.kernel`) evaluate the hose law and the
orifice flow function some two dozen times per communication step.  In CPython a call with
its argument tuple and its result tuple costs about as much as the law's arithmetic, so the
kernels inline them; writing the law twice (a function here, text in the generator there)
would give two implementations of one equation.  A :class:`Law` holds the statements once.
:attr:`Law.function` is compiled from them (what the interpreted reference calls) and
:meth:`Law.inline` writes the same statements, names renamed, into generated source, so that
both perform the same floating-point operations in the same order: the same bits
(``tests/test_kernel.py`` checks the kernels against the interpreted path).

The statements may use their parameters, their results, local temporaries, the keywords and
the names in :data:`GLOBALS`; they must assign every result on every path and not return.
"""
from __future__ import annotations

import io
import keyword
import math
import textwrap
import tokenize

GLOBALS = {"math": math}
"""Names a law's statements may use besides its own (passed to the compiled function)."""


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
    """

    def __init__(self, name, params, results, body, doc, defaults=None):
        self.name = name
        self.params = tuple(params)
        self.results = tuple(results)
        self.body = textwrap.dedent(body).strip("\n") + "\n"
        ret = ", ".join(self.results)
        defaults = defaults or {}
        signature = ", ".join(f"{p}={defaults[p]!r}" if p in defaults else p for p in self.params)
        source = (f"def {name}({signature}):\n"
                  + textwrap.indent(self.body, "    ") + f"    return {ret}\n")
        namespace = dict(GLOBALS)
        exec(compile(source, f"<law {name}>", "exec"), namespace)
        self.function = namespace[name]
        self.function.__doc__ = doc
        self.function.__module__ = __name__
        self._lines = _lines(self.body)

    def inline(self, write, args, results, prefix):
        """Write the statements into generated code through ``write(line)``.

        ``args`` maps each parameter to an expression (evaluated once, into a temporary, unless
        it is a plain name or number), ``results`` each result to the name that receives it;
        every other name of the body becomes ``prefix + name``.
        """
        rename = {}
        for param in self.params:
            expr = str(args[param])
            if expr.isidentifier() or _is_number(expr):
                rename[param] = expr
            else:
                rename[param] = prefix + param
                write(f"{prefix}{param} = {expr}")
        for result in self.results:
            rename[result] = results[result]
        for depth, words in self._lines:
            text = []
            for word, is_name in words:
                if is_name:
                    word = rename.get(word, prefix + word)
                    if word.startswith("-"):  # a negative number for a name
                        word = f"({word})"
                text.append(word)
            write("    " * depth + " ".join(text))


def _is_number(text):
    try:
        float(text.strip("()"))
    except ValueError:
        return False
    return True


def _lines(body):
    """The body as ``[(depth, [(word, is_name), ...]), ...]``: its logical lines, their
    indentation depth and their tokens, each flagged if it is a name to rename (not a keyword,
    not one of :data:`GLOBALS`, not an attribute after a dot)."""
    lines, words, depth = [], [], 0
    for tok in tokenize.generate_tokens(io.StringIO(body).readline):
        if tok.type == tokenize.INDENT:
            depth += 1
        elif tok.type == tokenize.DEDENT:
            depth -= 1
        elif tok.type in (tokenize.NEWLINE, tokenize.NL):
            if words:
                lines.append((depth, words))
            words = []
        elif tok.type not in (tokenize.COMMENT, tokenize.ENDMARKER):
            after_dot = bool(words) and words[-1][0] == "."
            is_name = (tok.type == tokenize.NAME and not keyword.iskeyword(tok.string)
                       and tok.string not in GLOBALS and not after_dot)
            words.append((tok.string, is_name))
    return lines
