"""Python 2 programs, translated on load into Python 3 that keeps Python 2's meaning (SPEC 3).

The 2019 robot ran Python 2.7. A program (or helper module) runs as Python 2 when its robot config
says `python = 2`, or by default (`"auto"`) when it is not valid Python 3 but is valid Python 2.

Translation happens on load, in two stages, and always gives the same result for the same source
(the first stage, the slow one, is kept on disk: python2_cache.py):
1. Syntax (python2_syntax.py, with fissix, the maintained fork of lib2to3): print and exec
   statements, `except E, e`, `raise E, msg`, backticks, `<>`, `0777`, `10L`, `ur""`, tuple
   parameters, `__metaclass__`...
   Our own print fixer turns a print statement into a call of the runtime's `__py2_print__`, which
   keeps Python 2's softspace rules and its 12-digit `str()` of floats. Each output line is mapped
   back to the line it came from, so tracebacks and log lines name the original lines.
2. Meaning, on the Python 3 syntax tree: `/` of two integers floors (unless the module says
   `from __future__ import division`), `d.keys()` & co. return lists, `has_key`, `iteritems`,
   `sort(cmp)`, `it.next()`, `str(float)`, `"%s" % float`, `e.message`, and class methods such as
   `__nonzero__`, `__div__`, `next` and `__cmp__` get their Python 3 names. These become calls of
   helpers that python2_runtime.py defines in robot space; builtins that changed (`range`, `map`,
   `round`, `xrange`, `raw_input`, `cmp`, `reduce`...) and modules that changed (`string.letters`,
   `time.clock`, `sys.maxint`, `math.floor`, `Queue`, `StringIO`...) come from there too.

What cannot be translated (a name that is a keyword in Python 3, `import *` in a function...) is a
`Python2Error` naming the file, line and construct: that robot does not start.
"""

from __future__ import annotations

import ast
import contextlib
import gc
import io
import keyword
import tokenize as std_tokenize

from robocon.engine import python2_cache
from robocon.engine.instrument import FastTransformer, located as _located
from robocon.engine.python2_cache import TranslationCache

PRINT = "__py2_print__"
# Names the translated code calls; python2_runtime.py defines each one.
HELPERS = ("__py2_print__", "__py2_div__", "__py2_idiv__", "__py2_idiv_attr__", "__py2_idiv_item__",
           "__py2_listed__", "__py2_iter_method__", "__py2_view_method__", "__py2_has_key__",
           "__py2_sort__", "__py2_next__", "__py2_str__", "__py2_format__", "__py2_message__",
           "__py2_cmp_methods__")
_PY2_KEYWORDS = frozenset({"and", "as", "assert", "break", "class", "continue", "def", "del", "elif", "else",
                           "except", "exec", "finally", "for", "from", "global", "if", "import", "in", "is",
                           "lambda", "not", "or", "pass", "print", "raise", "return", "try", "while", "with",
                           "yield"})


class Python2Error(SyntaxError):
    """A Python 2 program that cannot run: not valid Python 2, or a construct with no Python 3
    translation. str() is one line: "<file>:<line>: <what>"."""

    def __init__(self, filename: str, lineno: int | None, what: str):
        super().__init__(what, (filename, lineno or 1, None, None))
        self.what = what

    def __str__(self):
        return f"{self.filename}:{self.lineno}: {self.what}"


def _remap(tree: ast.AST, lines: list[int]) -> None:
    top = len(lines) - 1

    def orig(n):
        return lines[min(max(n, 1), top)] or 1

    for node in ast.walk(tree):
        if "lineno" in node._attributes and hasattr(node, "lineno"):
            start = orig(node.lineno)
            end = max(orig(node.end_lineno or node.lineno), start)
            node.lineno, node.end_lineno = start, end
            if end == start and node.end_col_offset is not None and node.end_col_offset < node.col_offset:
                node.end_col_offset = node.col_offset


def _code_moved(text: str, lines: list[int]) -> bool:
    """Whether a line of `text` that holds code comes from another line of the original. A blank
    or comment line takes the number of the code line before it in the line map, but no node of
    the tree starts or ends on one: where only those differ, remapping would change nothing."""
    if "\r" in text:   # a line break of the compiler's that split("\n") would not see
        return any(n != origin for n, origin in enumerate(lines[1:], 1))
    for n, row in enumerate(text.split("\n"), 1):
        if n < len(lines) and lines[n] != n:
            code = row.lstrip()
            if code and not code.startswith("#"):
                return True
    return False


# --------------------------------------------------------------------------------------------------
# Stage 2: meaning (the Python 3 syntax tree)


def _untranslatable(exc: SyntaxError, filename: str, lines: list[int], text: str) -> Python2Error:
    n = exc.lineno or 1
    line = lines[min(n, len(lines) - 1)] if lines else n
    row = text.splitlines()[n - 1] if 0 < n <= len(text.splitlines()) else ""
    words = [w for w in _names(row) if keyword.iskeyword(w) and w not in _PY2_KEYWORDS
             and w not in ("True", "False", "None")]
    if words:
        what = (f"cannot run as Python 2: {words[0]!r} is a name here, but a keyword in Python 3 "
                f"(rename it to run this program)")
    else:
        what = f"cannot run as Python 2: this line has no Python 3 translation ({exc.msg})"
    return Python2Error(filename, line, what)


def _names(row: str) -> list[str]:
    try:
        return [t.string for t in std_tokenize.generate_tokens(io.StringIO(row).readline)
                if t.type == std_tokenize.NAME]
    except (std_tokenize.TokenError, SyntaxError):
        return []



def _helper(name: str, args: list, like: ast.AST) -> ast.Call:
    return _located(ast.Call(ast.Name(name, ast.Load()), args, []), like)


_LISTED = frozenset({"keys", "values", "items"})
_ITER = frozenset({"iterkeys", "itervalues", "iteritems"})
_VIEW = frozenset({"viewkeys", "viewvalues", "viewitems"})
_ALIASES = (("__nonzero__", "__bool__"), ("__div__", "__truediv__"), ("__rdiv__", "__rtruediv__"),
            ("__idiv__", "__itruediv__"), ("next", "__next__"), ("__unicode__", "__str__"))


class _Meaning(FastTransformer):
    """Python 2's meaning for the parts of Python 3 that look the same but mean otherwise."""

    # Nodes with nothing under them that _Meaning changes: a visit would only look at them.
    bare = (ast.Name, ast.Constant, ast.expr_context, ast.operator, ast.boolop, ast.unaryop, ast.cmpop)

    def __init__(self, division: bool):
        super().__init__()
        self.true_division = division

    def visit_BinOp(self, node):
        self.generic_visit(node)
        if isinstance(node.op, ast.Div) and not self.true_division:
            return _helper("__py2_div__", [node.left, node.right], node)
        if isinstance(node.op, ast.Mod) and isinstance(node.left, ast.Constant) and isinstance(node.left.value, str):
            return _helper("__py2_format__", [node.left, node.right], node)
        return node

    def visit_AugAssign(self, node):
        self.generic_visit(node)
        if not isinstance(node.op, ast.Div) or self.true_division:
            return node
        target = node.target
        if isinstance(target, ast.Name):
            load = _located(ast.Name(target.id, ast.Load()), target)
            return _located(ast.Assign([target], _helper("__py2_idiv__", [load, node.value], node)), node)
        if isinstance(target, ast.Attribute):
            call = _helper("__py2_idiv_attr__", [target.value, ast.Constant(target.attr), node.value], node)
        else:
            index = target.slice
            if isinstance(index, ast.Slice):
                index = ast.Call(ast.Name("slice", ast.Load()),
                                 [index.lower or ast.Constant(None), index.upper or ast.Constant(None),
                                  index.step or ast.Constant(None)], [])
            call = _helper("__py2_idiv_item__", [target.value, index, node.value], node)
        return _located(ast.Expr(call), node)

    def visit_Call(self, node):
        self.generic_visit(node)
        func = node.func
        bare = not node.args and not node.keywords
        if isinstance(func, ast.Attribute):
            name = func.attr
            if name in _LISTED and bare:
                return _helper("__py2_listed__", [node], node)
            if name in _ITER and bare:
                return _helper("__py2_iter_method__", [func.value, ast.Constant(name)], node)
            if name in _VIEW and bare:
                return _helper("__py2_view_method__", [func.value, ast.Constant(name)], node)
            if name == "has_key" and len(node.args) == 1 and not node.keywords:
                return _helper("__py2_has_key__", [func.value, node.args[0]], node)
            if name == "next" and bare:
                return _helper("__py2_next__", [func.value], node)
            if name == "sort" and (node.args or any(k.arg == "cmp" for k in node.keywords)):
                call = _helper("__py2_sort__", [func.value, *node.args], node)
                call.keywords = node.keywords
                return call
        elif isinstance(func, ast.Name) and func.id == "str" and len(node.args) == 1 and not node.keywords \
                and not isinstance(node.args[0], ast.Starred):
            return _helper("__py2_str__", node.args, node)
        return node

    def visit_Attribute(self, node):
        self.generic_visit(node)
        if node.attr == "message" and isinstance(node.ctx, ast.Load):
            return _helper("__py2_message__", [node.value], node)
        return node

    def visit_ClassDef(self, node):
        self.generic_visit(node)
        defined = set()
        for stmt in node.body:
            if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef)):
                defined.add(stmt.name)
            elif isinstance(stmt, ast.Assign):
                defined.update(t.id for t in stmt.targets if isinstance(t, ast.Name))
        end = node.body[-1]
        extra = []
        for old, new in _ALIASES:
            if old in defined and new not in defined:
                extra.append(ast.Assign([ast.Name(new, ast.Store())], ast.Name(old, ast.Load())))
                defined.add(new)
        if "__cmp__" in defined:
            # __lt__, __eq__... from __cmp__, where the class does not define them itself.
            missing = [n for n in ("__lt__", "__le__", "__gt__", "__ge__", "__eq__", "__ne__") if n not in defined]
            if missing:
                targets = ast.Tuple([ast.Name(n, ast.Store()) for n in missing], ast.Store())
                extra.append(ast.Assign([targets], _helper("__py2_cmp_methods__",
                                                           [ast.Constant(" ".join(missing))], end)))
                defined.update(missing)
        if "__eq__" in defined and "__hash__" not in defined:
            # Python 2 kept the identity hash of a class that defines __eq__ (Python 3 drops it).
            extra.append(ast.Assign([ast.Name("__hash__", ast.Store())],
                                    ast.Attribute(ast.Name("object", ast.Load()), "__hash__", ast.Load())))
        for stmt in extra:
            _located(stmt, end)
            node.body.append(stmt)
        return node


# --------------------------------------------------------------------------------------------------
# Public API


def translate(source: str, filename: str, cache: TranslationCache | None = None) -> tuple[ast.Module, frozenset]:
    """The Python 3 syntax tree (original line numbers) of a Python 2 module, and its
    `from __future__` features. Raises Python2Error.

    The syntax stage's result comes from `cache` (python2_cache.default() unless given) when it
    holds this source; fissix is imported only when it does not."""
    cache = python2_cache.default() if cache is None else cache
    with _collector_paused():
        found = cache.get(source)
        if found is None:
            from robocon.engine.python2_syntax import syntax

            found = syntax(source, filename)
            cache.put(source, found)
        out, lines, features = found
        try:
            module = ast.parse(out, filename=filename)
        except SyntaxError as exc:
            raise _untranslatable(exc, filename, lines, out) from None
        if _code_moved(out, lines):
            _remap(module, lines)     # only where a fixer added or removed lines
        module = _Meaning("division" in features).visit(module)
    return module, features


@contextlib.contextmanager
def _collector_paused():
    """Python's cyclic garbage collector held off while a module is translated: the translation
    makes tens of thousands of objects (fissix's tree, the syntax tree) that all live until it
    ends, and each collection it would set off walks them (a full one, the whole heap) to free
    nothing; about a tenth of a load went to that. What the translation leaves is
    collected afterwards, as usual. Where the collector was off already, it stays off."""
    if not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.enable()


def translated_source(source: str, filename: str = "<python2>") -> str:
    """The Python 3 text of a Python 2 module (for reading what a program became)."""
    return ast.unparse(translate(source, filename)[0])


def is_python2(source: str) -> bool:
    """Whether the source is valid Python 2."""
    from robocon.engine.python2_syntax import parses

    return parses(source)


def choose(source: str, filename: str, setting, prefer: int = 3,
           cache: TranslationCache | None = None) -> tuple[int, ast.Module, frozenset]:
    """(2 or 3, syntax tree, future features) for a module, given the robot config's `python`
    setting (2, 3 or "auto"). Raises SyntaxError (with a hint when a Python 3 program looks like
    Python 2) or Python2Error. `cache`: as for translate.

    prefer=2 (a helper module of a program that is Python 2): with "auto", a module that is valid
    in both is read as Python 2, as its program is."""
    if setting == 2:
        module, features = translate(source, filename, cache)
        return 2, module, features
    if setting == "auto" and prefer == 2:
        try:
            module, features = translate(source, filename, cache)
            return 2, module, features
        except Python2Error as py2:
            try:
                return 3, ast.parse(source, filename=filename), frozenset()
            except SyntaxError:
                raise py2 from None
    try:
        return 3, ast.parse(source, filename=filename), frozenset()
    except SyntaxError as exc:
        error = exc
    if setting == 3:
        if is_python2(source):
            error.msg += ' (this looks like a Python 2 program: set python = 2, or "auto", in its robot config)'
            error.args = (error.msg, *error.args[1:])
        raise error
    try:
        module, features = translate(source, filename, cache)
    except Python2Error as py2:
        if not _looks_like_python2(error, py2):
            raise error from None
        if "(as Python 2)" in py2.what:
            py2.what = py2.what.replace("(as Python 2)", "(read as Python 2, since it is not valid Python 3 "
                                        f"either: line {error.lineno}: {error.msg})")
        raise py2 from None
    return 2, module, features


def _looks_like_python2(py3: SyntaxError, py2: Python2Error) -> bool:
    """A program that is neither: is it Python 2 with a mistake? (Python 2 got further into it, or
    Python 3 stumbled on a print or exec statement.)"""
    if "Missing parentheses in call to" in (py3.msg or ""):
        return True
    return (py2.lineno or 0) > (py3.lineno or 0) or "cannot run as Python 2" in py2.what
