"""Python 2's syntax in Python 3's, with fissix (the maintained fork of lib2to3): stage 1 of
engine/python2.py, imported only when a program needs it.

Stock fissix fixers translate what is only spelled differently (`except E, e`, `raise E, msg`, exec
and backticks, tuple parameters, `__metaclass__`...), one pass over the tokens what is one token
(`<>`, `0777`, `10L`, `ur""`, tabs in indentation, expanded as Python 2 read them), and our print
fixer turns every print statement into a call of the runtime's `__py2_print__`. The source is
parsed into fissix's tree by python2_parser (fissix's parser, without its search). `syntax()` returns
the Python 3 text and, for each of its lines, the original line it came from. engine/python2.py
keeps what it returns in python2_cache, so this module (and fissix) is imported only for a source
it has not seen.
"""

from __future__ import annotations

import contextlib
import functools
import operator

import fissix
from fissix.pgen2 import driver, pgen

from robocon.engine import python2_cache, python2_parser
from robocon.engine.python2 import PRINT, Python2Error


@contextlib.contextmanager
def _grammar_tables():
    """fissix builds its grammar tables on first import and keeps them in ~/.cache/fissix, whose
    making fails in a read-only home: keep them in robocon's cache folder instead, or, where
    there is none, build them in memory (some tens of milliseconds) and keep nothing."""
    folder = python2_cache.folder("fissix-" + fissix.__version__)
    if folder is not None:
        fissix.CACHE_DIR = folder
        yield
        return
    load = driver.load_grammar
    driver.load_grammar = lambda source, *args, **kwargs: pgen.generate_grammar(source)
    try:
        yield
    finally:
        driver.load_grammar = load


with _grammar_tables():
    from fissix import fixer_base, pygram, pytree
from fissix.fixer_util import Comma, Name, find_root  # noqa: E402 (after the grammar tables)
from fissix.fixes import (fix_apply, fix_except, fix_exec, fix_funcattrs, fix_getcwdu, fix_metaclass,  # noqa: E402
                          fix_methodattrs, fix_raise, fix_repr, fix_sys_exc, fix_throw, fix_tuple_params,
                          fix_xreadlines)
from fissix.pgen2 import parse, token, tokenize  # noqa: E402
from fissix.refactor import RefactoringTool, _detect_future_features  # noqa: E402


class _FixPrint(fixer_base.BaseFix):
    """`print a, b,` -> `__py2_print__(None, True, a, b)`; `print >>f, x` -> `__py2_print__(f, False, x)`.

    Every print statement becomes a call, even `print("a", "b")`, which Python 2 printed as the tuple
    ('a', 'b'): the parenthesised expression is one item, as it was."""

    BM_compatible = True
    PATTERN = """simple_stmt< any* bare='print' any* > | print_stmt"""

    def transform(self, node, results):
        bare = results.get("bare")
        if bare:
            if not self.options["print_function"]:     # with it, `print` alone only names the function
                bare.replace(_call(PRINT, [Name("None"), Name("False")], bare.prefix))
            return None
        args = node.children[1:]
        target = Name("None")
        comma = False
        if args and args[-1] == Comma():
            args = args[:-1]
            comma = True
        if args and args[0] == pytree.Leaf(token.RIGHTSHIFT, ">>"):
            target = args[1].clone()
            args = args[3:]
        comma_leaf = Comma()
        items = [arg.clone() for arg in args if arg != comma_leaf]
        return _call(PRINT, [target, Name("True" if comma else "False"), *items], node.prefix)


def _call(name: str, args: list, prefix: str):
    nodes = []
    for i, arg in enumerate(args):
        arg.prefix = "" if i == 0 else " "
        if i:
            nodes.append(Comma())
        nodes.append(arg)
    arglist = pytree.Node(pygram.python_symbols.arglist, nodes) if len(nodes) > 1 else nodes[0]
    trailer = pytree.Node(pygram.python_symbols.trailer,
                          [pytree.Leaf(token.LPAR, "("), arglist, pytree.Leaf(token.RPAR, ")")])
    return pytree.Node(pygram.python_symbols.power, [Name(name), trailer], prefix=prefix)


class _FixMetaclass(fix_metaclass.FixMetaclass):
    """fissix's, noting on the tree that the line map is needed where it rewrites a class (it
    moves the `__metaclass__` line into the class's bases). Its pattern matches every class; it
    leaves alone those without one."""

    def transform(self, node, results):
        if fix_metaclass.has_metaclass(node):
            find_root(node).lines_moved = True
        return super().transform(node, results)


class _FixTupleParams(fix_tuple_params.FixTupleParams):
    """fissix's, for a def only where it has a tuple parameter, noting on the tree that the line
    map is needed where it unpacks one (on a line of its own in the body). Its pattern matches
    every def with parameters, and its transform leaves alone those without a tuple among them:
    match() passes over them first, without matching the pattern (whose `suite=any+` is slow)."""

    def match(self, node):
        if node.type == self.syms.funcdef and not self._tuple_in(node.children[2].children[1:-1]):
            return False
        return super().match(node)

    def _tuple_in(self, between) -> bool:
        """Whether the parameters between a def's brackets (none, or one node) hold a tuple."""
        syms = self.syms
        return bool(between) and (between[0].type == syms.tfpdef or between[0].type == syms.typedargslist
                                  and any(a.type == syms.tfpdef for a in between[0].children))

    def transform(self, node, results):
        if "lambda" in results or self._tuple_in([results["args"]]):
            find_root(node).lines_moved = True
        return super().transform(node, results)


class _FixExcept(fix_except.FixExcept):
    """fissix's, noting that the line map is needed only where it adds a line: `except E, e:`
    becomes `except E as e:` on the same line; a target that is not a name (`except E, (a, b):`,
    `except E, self.e:`) becomes an assignment of its own, on a new line in the handler."""

    def transform(self, node, results):
        for clause in results["cleanup"]:      # the clauses fissix's transform rewrites
            children = clause.children
            if (clause.type == self.syms.except_clause and len(children) == 4 and children[2].value != "as"
                    and children[3].type != token.NAME):
                find_root(node).lines_moved = True
        return super().transform(node, results)


_FIXERS = (fix_apply.FixApply, _FixExcept, fix_exec.FixExec, fix_funcattrs.FixFuncattrs,
           fix_getcwdu.FixGetcwdu, _FixMetaclass, fix_methodattrs.FixMethodattrs,
           fix_raise.FixRaise, fix_repr.FixRepr, fix_sys_exc.FixSysExc, fix_throw.FixThrow,
           _FixTupleParams, fix_xreadlines.FixXreadlines, _FixPrint)


class _Tool(RefactoringTool):
    """A RefactoringTool with our fixer list, in a fixed order."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # Every fixer here goes through the bottom matcher (refactor_tree relies on it).
        assert not self.bmi_pre_order and not self.bmi_post_order

    def get_fixers(self):
        pre, post = [], []
        for cls in _FIXERS:
            fixer = cls(self.options, self.fixer_log)
            (pre if fixer.order == "pre" else post).append(fixer)
        by_order = operator.attrgetter("run_order")
        return sorted(pre, key=by_order), sorted(post, key=by_order)

    def log_error(self, msg, *args, **kwargs):
        raise RuntimeError(msg % args)

    def refactor_tree(self, tree, name):
        """fissix's RefactoringTool.refactor_tree, step for step, for fixers that all go through
        the bottom matcher, with its walks of the tree (leaves, depth, post-order, each a
        recursion of generators in pytree) done by loops: the same matches, in the same order,
        applied the same way."""
        fixers = self.pre_order + self.post_order
        for fixer in fixers:
            fixer.start_tree(tree, name)
        root = self.BM.root
        match_set = _bottom_matches(root, tree)
        while any(match_set.values()):
            for fixer in self.BM.fixers:
                matches = match_set.get(fixer)
                if not matches:
                    continue
                matches.sort(key=_depth, reverse=True)     # apply from the bottom of the tree up
                if fixer.keep_line_order:
                    matches.sort(key=pytree.Base.get_lineno)
                for node in list(matches):
                    if node in matches:
                        matches.remove(node)
                    if not _rooted(node):
                        continue                            # cut off by an earlier transformation
                    if node.fixers_applied and fixer in node.fixers_applied:
                        continue                            # never the same fixer again
                    results = fixer.match(node)
                    if not results:
                        continue
                    new = fixer.transform(node, results)
                    if new is None:
                        continue
                    node.replace(new)
                    for below in _nodes(new):               # not this fixer again, here or below
                        if not below.fixers_applied:
                            below.fixers_applied = []
                        below.fixers_applied.append(fixer)
                    for fxr, found in _bottom_matches(root, new).items():   # what the new code matches
                        match_set.setdefault(fxr, []).extend(found)
        for fixer in fixers:
            fixer.finish_tree(tree, name)
        return tree.was_changed


def _bottom_matches(automaton, tree) -> dict:
    """fissix's BottomMatcher.run(tree.leaves()) (btm_matcher.py), step for step, with the leaves
    walked by a loop (_leaves): {fixer: the nodes it may match, in the order run finds them}.
    Like run, it marks the nodes it has been through (was_checked), and a node with a `;` among
    its children as not, so that a later run goes through it again."""
    Leaf = pytree.Leaf
    results = {}
    current = automaton
    for node in _leaves(tree):
        while node:
            node.was_checked = True
            for child in node.children:
                if isinstance(child, Leaf) and child.value == ";":
                    node.was_checked = False
                    break
            label = node.value if node.type == 1 else node.type
            table = current.transition_table
            if label in table:
                current = table[label]
                for fixer in current.fixers:
                    results.setdefault(fixer, []).append(node)
            else:
                current = automaton                 # no match here: the automaton starts again
                parent = node.parent
                if parent is not None and parent.was_checked:
                    break                           # what is above was checked already
                table = automaton.transition_table
                if label in table:
                    current = table[label]
                    for fixer in current.fixers:
                        results.setdefault(fixer, []).append(node)
            node = node.parent
    return results


def _depth(node) -> int:
    """pytree's Base.depth: how many parents above `node`."""
    n = 0
    node = node.parent
    while node is not None:
        n += 1
        node = node.parent
    return n


def _rooted(node) -> bool:
    """Whether fixer_util.find_root finds the file_input node above (or at) `node`."""
    file_input = pygram.python_symbols.file_input
    while node.type != file_input:
        node = node.parent
        if not node:
            return False
    return True


def _nodes(tree):
    """Every node and leaf of a fissix tree (in no particular order)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        stack.extend(node.children)


@functools.lru_cache(maxsize=2)
def _tool(print_function: bool) -> _Tool:
    return _Tool([], {"print_function": print_function})


def _parse(source: str, filename: str, features: frozenset):
    """The fissix tree of Python 2 source; Python2Error if it is not Python 2."""
    tool = _tool("print_function" in features)
    try:
        return python2_parser.parser(tool.driver.grammar).parse_string(source)
    except parse.ParseError as exc:
        line = exc.context[1][0] if exc.context else None
        raise Python2Error(filename, line, f"invalid syntax (as Python 2) near {exc.value!r}") from None
    except (tokenize.TokenError, IndentationError, SyntaxError) as exc:
        line = getattr(exc, "lineno", None) or (exc.args[1][0] if len(exc.args) > 1 else None)
        raise Python2Error(filename, line, f"{exc.args[0]} (as Python 2)") from None


def _leaves(tree):
    """The leaves of a fissix tree in order (without pytree's recursive generators)."""
    stack = [tree]
    pop, extend = stack.pop, stack.extend
    while stack:
        node = pop()
        children = node.children
        if children:
            extend(reversed(children))
        elif isinstance(node, pytree.Leaf):
            yield node


def _literals_and_tabs(tree, tabs: bool) -> None:
    """One pass over the leaves: `0777` -> `0o777` and `10L` -> `10` (Python 2's octal and long
    literals), `ur"..."` -> `r"..."` (Python 3 has no ur prefix; u alone is fine), `<>` -> `!=`
    (what fissix's fix_ne does, without its walk over the whole tree), and, if the
    source has tabs, indentation tabs expanded as Python 2 read them (up to the next multiple of
    8 columns; Python 3 refuses to mix tabs and spaces), never inside strings."""
    NUMBER, STRING, INDENT, NOTEQUAL = token.NUMBER, token.STRING, token.INDENT, token.NOTEQUAL
    line_start = (token.NEWLINE, token.INDENT, token.DEDENT)
    at_line_start = True
    for leaf in _leaves(tree):
        kind, value = leaf.type, leaf.value
        if kind == NUMBER:
            if value[-1] in "lL":
                value = value[:-1]
            if len(value) > 1 and value[0] == "0" and value.isdigit() and value.strip("0"):
                value = "0o" + value[1:]
            leaf.value = value
        elif kind == STRING and value[:2].lower() == "ur":
            leaf.value = value[1:]
        elif kind == NOTEQUAL and value == "<>":
            leaf.value = "!="
        if tabs:
            prefix = leaf.prefix
            if "\t" in prefix:
                head, nl, tail = prefix.rpartition("\n")
                if nl or at_line_start:
                    leaf.prefix = head + nl + tail.expandtabs(8)
            if kind == INDENT and "\t" in value:
                leaf.value = value.expandtabs(8)
            at_line_start = kind in line_start or value.endswith("\n")


def _line_map(tree) -> list[int]:
    """lines[n] = the original line that output line n (from 1) of str(tree) came from: that of the
    first original token on it (a line a fixer inserted belongs to the line of its tokens)."""
    lines = [0, 0]
    for leaf in _leaves(tree):
        lines.extend([0] * leaf.prefix.count("\n"))
        if lines[-1] == 0 and leaf.lineno:
            lines[-1] = leaf.lineno
        for k in range(str(leaf.value).count("\n")):     # str: fix_sys_exc makes a NUMBER of an int
            lines.append(leaf.lineno + k + 1 if leaf.type == token.STRING and leaf.lineno else 0)
    last = 1
    for n in range(1, len(lines)):
        if lines[n]:
            last = lines[n]
        else:
            lines[n] = last
    return lines


def future_features(source: str) -> frozenset:
    """The `from __future__ import` features a module names (print_function, division...)."""
    return frozenset(_detect_future_features(source))


def syntax(source: str, filename: str) -> tuple[str, list[int], frozenset]:
    """(Python 3 text, original line of each of its lines (from 1), __future__ features) of Python 2
    source. Raises Python2Error if it is not Python 2 or a fixer fails on it."""
    text = source if source.endswith("\n") else source + "\n"
    features = future_features(text)
    tree = _parse(text, filename, features)
    _literals_and_tabs(tree, "\t" in text)
    try:
        _tool("print_function" in features).refactor_tree(tree, filename)
    except Exception as exc:   # a fixer that cannot handle a construct
        raise Python2Error(filename, None, f"cannot run as Python 2: the translation failed ({exc})") from None
    lines = _line_map(tree) if getattr(tree, "lines_moved", False) else None
    out = _dismantle(tree)
    return out, list(range(out.count("\n") + 2)) if lines is None else lines, features


def _dismantle(tree) -> str:
    """Unlink a fissix tree, each of whose nodes points to its parent and back, so that it is
    freed at once by reference counting when the translation drops it, not by a later collection
    that must first walk all of it (about a tenth of a translation's time); and its text,
    str(tree), read on the way (pytree's str is a recursion over the same tree)."""
    pieces = []
    stack = [tree]
    pop, push, extend = stack.pop, pieces.append, stack.extend
    while stack:
        node = pop()
        node.parent = None
        children = node.children
        if children:
            extend(reversed(children))
        else:
            push(str(node))      # a leaf's prefix and value ("" for a node with no children)
    return "".join(pieces)


def parses(source: str) -> bool:
    """Whether the source is valid Python 2."""
    text = source if source.endswith("\n") else source + "\n"
    try:
        _parse(text, "<source>", future_features(text))
    except Python2Error:
        return False
    return True
