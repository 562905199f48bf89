"""engine/python2_parser.py gives the tree fissix's own parser gives, leaf for leaf, and fails
where it fails, with the same error (the translation and so verify depend on it)."""

from pathlib import Path

import fissix
import pytest
from fissix import pytree
from fissix.fixes import fix_except, fix_metaclass, fix_tuple_params
from fissix.pgen2 import parse

from robocon import examples
from robocon.engine import python2_parser, python2_syntax

FISSIX_DATA = Path(fissix.__file__).parent / "tests" / "data"

# Every construct the translation handles, and the layouts the prefixes must keep.
CONSTRUCTS = '''\
# -*- coding: utf-8 -*-
"""A module docstring."""
import sys, os.path as p
from . import helper
from __future__ import division
print "a", "b",
print >>sys.stderr, "x"; print
print("a", "b")
exec "x = 1" in {}
try:
    raise ValueError, "no"
except ValueError, e:
    print `e`, e.message
x = 0777 + 10L + 0xffL
if x <> 2 and ur"s" != u"t":
	y = [i for i in xrange(3)]  # a tab
def f(a, (b, c)=(1, 2), *args, **kw):
    return lambda (d, e): d / e
class C:
    __metaclass__ = type
    def __cmp__(self, other): return cmp(1, 2)
d = {1: 2}
if d.has_key(1): pass
s = """a
b""" \\
    "c"
for k, v in sorted(d.iteritems(), cmp=lambda a, b: 0): print k,
while 0:
    break
else:
    pass
with open("f") as g, open("h") as h: pass
@dec(1)
def g(): yield
'''


def _shape(tree):
    """Everything of a tree that its translation can depend on, in order."""
    shape, stack = [], [tree]
    while stack:
        node = stack.pop()
        attributes = sorted(name for name in vars(node) if name not in ("used_names", "lines_moved"))
        if isinstance(node, pytree.Leaf):
            shape.append(("leaf", node.type, node.value, node.prefix, node.lineno, node.column,
                          _fixers(node.fixers_applied), attributes))
        else:
            assert all(child.parent is node for child in node.children)
            shape.append(("node", node.type, len(node.children), _fixers(node.fixers_applied), attributes))
            stack.extend(reversed(node.children))
    return shape


def _fixers(applied):
    """The fixers a node was made by, by name (ours named as the fissix fixer each extends)."""
    return None if applied is None else [type(fixer).__name__.lstrip("_") for fixer in applied]


def _both(source, print_function=False):
    """(fissix's result, ours) for `source`: its tree's shape and used_names, or the error."""
    driver = python2_syntax._tool(print_function).driver

    def result(parse_string):
        try:
            tree = parse_string(source)
        except parse.ParseError as exc:
            return ("ParseError", exc.msg, exc.type, exc.value, exc.context)
        except Exception as exc:     # the tokenizer's errors
            return (type(exc).__name__, exc.args)
        assert str(tree) == source
        return _shape(tree), sorted(tree.used_names)

    return result(driver.parse_string), result(python2_parser.parser(driver.grammar).parse_string)


@pytest.mark.parametrize("print_function", [False, True])
@pytest.mark.parametrize("name", ["py2_test_grammar.py", "py3_test_grammar.py", "infinite_recursion.py",
                                  "crlf.py", "different_encoding.py"])
def test_fissix_test_files_give_fissix_trees(name, print_function):
    source = (FISSIX_DATA / name).read_text(encoding="utf-8")
    theirs, ours = _both(source, print_function)
    assert ours == theirs


@pytest.mark.parametrize("print_function", [False, True])
def test_every_construct_translated_gives_fissix_tree(print_function):
    theirs, ours = _both(CONSTRUCTS, print_function)
    assert ours == theirs
    if not print_function:      # 20 statements (the two prints after `;` are one) and the end
        assert theirs[0][0][:3] == ("node", python2_syntax.pygram.python_symbols.file_input, 21)


def test_example_program_gives_fissix_tree():
    theirs, ours = _both(examples.path("hello2019.py").read_text())
    assert ours == theirs


@pytest.mark.parametrize("source", [
    "x = = 1\n",               # bad input
    "print 'a'\n",             # bad input with print_function only
    "x = 1 $ 2\n",             # bad token
    "foo(1,\n",                # the tokenizer: EOF in a bracket
    "if x:\n        a\n    b\n",  # the tokenizer: a dedent to no level
    "def f(:\n    pass\n",
    "",
])
@pytest.mark.parametrize("print_function", [False, True])
def test_errors_are_fissix_errors(source, print_function):
    theirs, ours = _both(source, print_function)
    assert ours == theirs


def test_grammar_keeps_one_parser():
    grammar = python2_syntax._tool(False).driver.grammar
    assert python2_parser.parser(grammar) is python2_parser.parser(grammar)


# ---------------------------------------------------------------------------------------------
# python2_syntax's _Tool.refactor_tree (fissix's, with loops for its walks) gives fissix's result.

def _bench_program():
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_python2", FISSIX_ROOT / "benchmarks" / "bench_python2.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    return bench.python2_program()


FISSIX_ROOT = Path(__file__).resolve().parent.parent
# Everything the fixers rewrite, several times over and nested (a print of a backtick in an except
# in a def with a tuple parameter, in a class with a metaclass...).
FIXED = CONSTRUCTS.replace("from __future__ import division\n", "") + '''\
class M(object):
    __metaclass__ = Meta
    def f(self, (a, b), c=lambda (x, y): x):
        try:
            print >>sys.stderr, `a`, apply(f, (b,)), f.func_name, self.f.im_self,
        except (IOError, OSError), (n, m):
            raise E, "x", tb
        exec "y" in g
        return sys.exc_type, os.getcwdu(), g.throw(E, "v"), [l for l in f.xreadlines()]
def one((a, b)): print a; print `b`
'''


def _refactored(source, tool, refactor_tree):
    features = python2_syntax.future_features(source)
    tree = python2_syntax._parse(source, "t.py", features)
    refactor_tree(tool, tree, "t.py")
    text, shape, lines = str(tree), _shape(tree), python2_syntax._line_map(tree)
    assert python2_syntax._dismantle(tree) == text
    return text, shape, lines


PRINT_FUNCTION = "from __future__ import print_function\nimport sys\nprint('a', file=sys.stderr)\nprint\nx = `1`\n"


@pytest.mark.parametrize("which", ["constructs", "fixed", "bench", "hello2019", "print_function",
                                   "py2_test_grammar.py"])
def test_refactored_tree_is_fissixs(which, monkeypatch):
    """Our refactor_tree and fixers give what fissix's refactor_tree gives with its own fixers
    (ours only note where lines move, and pass over the defs fix_tuple_params leaves alone)."""
    source = {"constructs": CONSTRUCTS, "fixed": FIXED, "bench": _bench_program(), "print_function": PRINT_FUNCTION,
              "hello2019": examples.path("hello2019.py").read_text()}.get(which)
    if source is None:
        source = (FISSIX_DATA / which).read_text(encoding="utf-8")
    print_function = "print_function" in python2_syntax.future_features(source)
    ours = _refactored(source, python2_syntax._tool(print_function), python2_syntax._Tool.refactor_tree)
    stock = {python2_syntax._FixTupleParams: fix_tuple_params.FixTupleParams,
             python2_syntax._FixMetaclass: fix_metaclass.FixMetaclass, python2_syntax._FixExcept: fix_except.FixExcept}
    monkeypatch.setattr(python2_syntax, "_FIXERS", tuple(stock.get(cls, cls) for cls in python2_syntax._FIXERS))
    fissix_tool = python2_syntax._Tool([], {"print_function": print_function})
    assert not {type(f) for f in fissix_tool.pre_order + fissix_tool.post_order} & set(stock)
    theirs = _refactored(source, fissix_tool, python2_syntax.RefactoringTool.refactor_tree)
    assert ours == theirs
    assert ours[0] != source    # something was translated


@pytest.mark.parametrize("source, moved", [
    ("def f(a, b=1, *c):\n\n    print a\nclass C(object):\n    # c\n    x = lambda a, b: a\n", False),
    ("def f(a, (b, c)):\n    print a\n", True),
    ("def f((b, c)):\n    print b\n", True),
    ("g = lambda (a, b): a\n", True),
    ("class C:\n    __metaclass__ = M\n    x = 1\n", True),
    ("class C(object):\n    x = 1\n", False),
])
def test_the_line_map_is_made_only_where_a_fixer_may_move_lines(source, moved):
    """Matched but left alone (a def without a tuple parameter, a class without a metaclass): no
    line map, and the module's tree is the one the map would give."""
    from robocon.engine import python2

    text, lines, _ = python2_syntax.syntax(source, "t.py")
    if not moved:
        assert lines == list(range(len(lines)))
    tree = python2_syntax._parse(source, "t.py", frozenset())
    python2_syntax._tool(False).refactor_tree(tree, "t.py")
    assert getattr(tree, "lines_moved", False) == moved
    if not moved:
        import ast

        mapped = ast.parse(text)
        python2._remap(mapped, python2_syntax._line_map(tree))
        assert ast.dump(python2.translate(source, "t.py", python2.python2_cache.NONE)[0], include_attributes=True) \
            == ast.dump(python2._Meaning(False).visit(mapped), include_attributes=True)
