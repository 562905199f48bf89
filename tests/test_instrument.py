"""engine/instrument.py's fast walk gives the tree ast.NodeTransformer and ast.fix_missing_locations
give, node for node and location for location (the compiled code, and so every match file,
depends on it)."""

import ast
from pathlib import Path

import pytest

from robocon import examples
from robocon.engine import instrument, python2

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = sorted(Path(examples.__file__).parent.glob("*.py")) + sorted((ROOT / "engine").glob("*.py"))

# What the instrumenter inserts or guards, in every place it does it.
CONSTRUCTS = '''\
"""Docstring."""
import os, sys as s
from math import floor as f
def g(a, *b, c=1, **d):
    """Doc."""
    global q
    return [x for x in b if x] + [y async for y in d] if a else {k: v for k, v in d.items()}
async def h():
    async for z in y:
        pass
    while True:
        try:
            break
        except (ValueError, KeyError) as e:
            x._y = e.gi_frame
            del x.z
class C(object):
    k = lambda self, n=(1, 2): n[0] ** 2 - -n[1]
    def m(self): return __builtins__
for i, j in zip(range(3), "abc"): print(i, j, sep="")
'''


def _tree(source, name):
    return python2.translate(source, name)[0] if name.endswith("2019.py") else ast.parse(source, name)


def _reference(tree, calls, guard, monkeypatch):
    """What instrument() gave with NodeTransformer's own walk and fix_missing_locations after it."""

    class Reference(instrument._Instrumenter):
        visit = ast.NodeTransformer.visit
        generic_visit = ast.NodeTransformer.generic_visit

    with monkeypatch.context() as m:
        m.setattr(instrument, "located", lambda node, like: ast.copy_location(node, like))
        return ast.fix_missing_locations(Reference(calls, guard, "p.py").visit(tree))


@pytest.mark.parametrize("calls, guard", [(True, False), (False, False), (True, True)])
@pytest.mark.parametrize("path", [None, *PROGRAMS], ids=lambda p: "constructs" if p is None else p.name)
def test_instrumented_tree_is_node_transformers(path, calls, guard, monkeypatch):
    source, name = (CONSTRUCTS, "c.py") if path is None else (path.read_text(), path.name)
    fast = instrument.instrument(_tree(source, name), calls, guard, "p.py", complete=True)
    slow = _reference(_tree(source, name), calls, guard, monkeypatch)
    assert ast.dump(fast, include_attributes=True) == ast.dump(slow, include_attributes=True)


def test_a_tree_without_locations_gets_them():
    """A tree a program builds itself (exec of a syntax tree) may lack locations: they are filled in."""
    tree = ast.Module([ast.While(ast.Constant(False), [ast.Pass()], [])], [])
    code = compile(instrument.instrument(tree), "<ast>", "exec")
    exec(code, {instrument.TICK: None})
