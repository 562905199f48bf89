"""Rewrites a robot program's syntax tree so that running it costs simulated time.

Every loop iteration and every call of a function defined in the program charges the loop cost
(SPEC 5) through `__robocon_tick__()`, inserted as the first statement of each loop body and
each function body, and around each comprehension's iterable. Every `except` handler first calls
`__robocon_check__()`, so that a program cannot swallow the end of the match with a bare
`except:`. Line numbers are kept, so tracebacks point at the student's own lines.

No program may name the hooks (`__robocon_*`): it could replace them and run for free. With
--untrusted (guard=True), each attribute engine/untrusted.py watches (`x._y`, `x.gi_frame`,
every attribute set or deleted) is first passed through `__robocon_guard__(x, "name", store)`,
which refuses what a robot may not reach, at the program's line.
"""

import ast
import builtins
import copy

from robocon.engine.untrusted import watched

_compile = builtins.compile   # bound before patches.py puts the robot-aware one in its place

TICK = "__robocon_tick__"
ITER = "__robocon_iter__"
CHECK = "__robocon_check__"
GUARD = "__robocon_guard__"
HOOK_PREFIX = "__robocon"


def located(node: ast.AST, like: ast.AST) -> ast.AST:
    """`node`, made here, at the location of `like`, and every node made under it too (the nearest
    location above each, as ast.fix_missing_locations gives it, but without walking the whole
    tree: what is under a node that has a location already has one). Where `like` has none (a
    tree a program built), nothing: ast.fix_missing_locations fills it in later."""
    ast.copy_location(node, like)
    if not hasattr(node, "lineno"):
        return node
    stack = [(node, (node.lineno, node.col_offset, node.end_lineno, node.end_col_offset))]
    while stack:
        parent, where = stack.pop()
        for child in ast.iter_child_nodes(parent):
            if "lineno" not in child._attributes:
                stack.append((child, where))          # a node with no location of its own
            elif not hasattr(child, "lineno"):
                child.lineno, child.col_offset, child.end_lineno, child.end_col_offset = where
                stack.append((child, where))
    return node


def _call(name, node):
    return located(ast.Expr(ast.Call(ast.Name(name, ast.Load()), [], [])), node)


def _has_docstring(body):
    return (
        body
        and isinstance(body[0], ast.Expr)
        and isinstance(body[0].value, ast.Constant)
        and isinstance(body[0].value.value, str)
    )


class FastTransformer(ast.NodeTransformer):
    """ast.NodeTransformer, faster, for a transformer none of whose visit_ methods returns None or
    a list: visit() finds the handler by the node's type, and generic_visit() passes over the
    nodes of the types in `bare` (nodes with nothing under them that the transformer changes)."""

    bare: tuple = ()

    def __init__(self):
        self._handlers = {}
        for klass in type(self).__mro__:
            if klass is FastTransformer:
                break
            for name in vars(klass):
                if name.startswith("visit_"):
                    self._handlers.setdefault(getattr(ast, name[6:]), getattr(self, name))

    def visit(self, node):
        handler = self._handlers.get(type(node))
        return self.generic_visit(node) if handler is None else handler(node)

    def generic_visit(self, node):
        visit, bare = self.visit, self.bare
        for name in node._fields:
            value = getattr(node, name, None)
            if isinstance(value, list):
                for i, item in enumerate(value):
                    if isinstance(item, ast.AST) and not isinstance(item, bare):
                        value[i] = visit(item)
            elif isinstance(value, ast.AST) and not isinstance(value, bare):
                setattr(node, name, visit(value))
        return node


class _Instrumenter(FastTransformer):
    """Every node it makes has a location (that of the node it stands for or goes before)."""

    # Names are checked (no program may name the hooks): constants and operators alone are bare.
    bare = (ast.Constant, ast.expr_context, ast.operator, ast.boolop, ast.unaryop, ast.cmpop)

    def __init__(self, calls: bool = True, guard: bool = False, filename: str = "<string>"):
        super().__init__()
        self.calls = calls
        self.guard = guard
        self.filename = filename

    def _refuse(self, node, message):
        line = getattr(node, "lineno", None)
        raise SyntaxError(message, (self.filename, line, getattr(node, "col_offset", 0) + 1, None))

    def _hook_name(self, name, node):
        if name.startswith(HOOK_PREFIX):
            self._refuse(node, f"the name {name} is the simulator's (it charges the program's time)")

    def visit_Name(self, node):
        self._hook_name(node.id, node)
        if self.guard and node.id == "__builtins__":
            if not isinstance(node.ctx, ast.Load):
                self._refuse(node, "__builtins__ cannot be changed with --untrusted")
            return located(_guard_call(ast.Constant(None), "__builtins__", False), node)
        return node

    def visit_arg(self, node):
        self._hook_name(node.arg, node)
        return self.generic_visit(node)

    def visit_Attribute(self, node):
        self.generic_visit(node)
        self._hook_name(node.attr, node)
        if self.guard:
            store = not isinstance(node.ctx, ast.Load)
            if watched(node.attr, store):
                node.value = located(_guard_call(node.value, node.attr, store), node.value)
        return node

    def _names(self, node):
        for name in node.names:   # aliases of an import; names of global and nonlocal
            self._hook_name(name if isinstance(name, str) else name.asname or name.name, node)
        return self.generic_visit(node)

    visit_Import = visit_ImportFrom = visit_Global = visit_Nonlocal = _names

    def visit_ClassDef(self, node):
        self._hook_name(node.name, node)
        return self.generic_visit(node)

    def _function(self, node):
        self._hook_name(node.name, node)
        self.generic_visit(node)
        if self.calls:
            at = 1 if _has_docstring(node.body) else 0
            node.body.insert(at, _call(TICK, node.body[0]))
        return node

    visit_FunctionDef = _function
    visit_AsyncFunctionDef = _function

    def _loop(self, node):
        self.generic_visit(node)
        node.body.insert(0, _call(TICK, node.body[0]))
        return node

    visit_For = _loop
    visit_AsyncFor = _loop
    visit_While = _loop

    def visit_ExceptHandler(self, node):
        self.generic_visit(node)
        node.body.insert(0, _call(CHECK, node.body[0]))
        return node

    def visit_Lambda(self, node):
        self.generic_visit(node)
        if not self.calls:
            return node
        tick = ast.Call(ast.Name(TICK, ast.Load()), [], [])
        pair = ast.Tuple([tick, node.body], ast.Load())
        node.body = located(ast.Subscript(pair, ast.Constant(1), ast.Load()), node.body)
        return node

    def visit_comprehension(self, node):
        self.generic_visit(node)
        if not node.is_async:
            node.iter = located(ast.Call(ast.Name(ITER, ast.Load()), [node.iter], []), node.iter)
        return node


def _guard_call(value, name, store):
    return ast.Call(ast.Name(GUARD, ast.Load()), [value, ast.Constant(name), ast.Constant(store)], [])


def instrument(tree: ast.AST, calls: bool = True, guard: bool = False, filename: str = "<string>",
               complete: bool = False) -> ast.AST:
    """Return `tree` with the time-charging calls inserted (the tree is modified in place).
    calls=False charges loops only, not calls (for helpers that stand in for builtins); guard:
    the checks of --untrusted. A SyntaxError names a use of the simulator's own names.
    complete: every node of `tree` has its location already (ast.parse's trees, and the
    translation's), so none needs filling in (a walk of the whole tree spared)."""
    tree = _Instrumenter(calls, guard, filename).visit(tree)
    return tree if complete else ast.fix_missing_locations(tree)


def compile_tree(tree: ast.Module, filename: str, calls: bool = True, guard: bool = False):
    """Instrument and compile a parsed program (a Python 2 one arrives translated)."""
    return _compile(instrument(tree, calls, guard, filename, complete=True), filename, "exec", dont_inherit=True)


def compile_program(source: str, filename: str):
    """Parse, instrument and compile a program's source; SyntaxError propagates as Python raises it."""
    return compile_tree(ast.parse(source, filename=filename), filename)


def compile_instrumented(source, filename, mode: str, flags: int = 0, optimize: int = -1, feature_version: int = -1,
                         guard: bool = False):
    """compile() of code a program compiles itself (exec, eval, compile), instrumented like its
    modules (guard: with the checks of --untrusted); `source` is text, bytes or a syntax tree
    (which is copied, not changed). Errors are Python's own (a SyntaxError names the string's
    line)."""
    if isinstance(source, ast.AST):
        tree = copy.deepcopy(source)
    else:
        tree = _compile(source, filename, mode, flags | ast.PyCF_ONLY_AST, True, optimize,
                        _feature_version=feature_version)
    return _compile(instrument(tree, True, guard, filename), filename, mode, flags & ~ast.PyCF_ONLY_AST, True,
                    optimize)
