"""Python 2 programs run unmodified, with Python 2's meaning (SPEC 3, "Python 2 programs"; issue 9).

Every expected line is what Python 2.7 printed for the same statement (worked out by hand from
Python 2's rules: `/` floors on two integers, round() is half away from zero and returns a float,
print puts one space between items unless the last one written ended in a newline, str() of a
float has 12 significant digits, and so on).
"""

import ast

import pytest

from robocon.engine import python2
from robocon.engine.config import load_match
from robocon.engine.match import run_match
from robocon.verify import verify
from robocon.formats.reader import read_match

from conftest import events, prints, write_match


def test_the_issue_s_program_prints_what_python_2_printed(simulate):
    main = """\
    import helper
    print 7/2, -7/2, 7.0/2
    print round(2.5), round(-2.5), round(0.125, 2), round(7)
    print range(3), {}.keys(), list(xrange(2, 5))
    try:
        int("x")
    except ValueError, e:
        print "caught", e
    print "a", "b",
    print "c"
    print helper.half(9), helper.__name__
    """
    helper = """\
    def half(n):
        return n / 2
    """
    log, _ = simulate({"main.py": main}, files={"helper.py": helper}, duration=1)
    assert prints(log, 0) == [
        "3 -4 3.5",
        "3.0 -3.0 0.13 7.0",
        "[0, 1, 2] [] [2, 3, 4]",
        "caught invalid literal for int() with base 10: 'x'",
        "a b c",
        "4 helper",
    ]
    assert log.python2 == {"main.py", "helper.py"}   # the match file notes how each was read
    assert log.sources["main.py"].startswith("import helper\nprint 7/2")   # the original source


def test_from_future_import_division_is_honoured(simulate):
    log, _ = simulate({"p.py": """\
    from __future__ import division
    print 7/2, 7//2, -7/2
    x = 9
    x /= 2
    print x
    """, "q.py": """\
    print 7/2
    x = [9]
    x[0] /= 2
    x[0] /= 2.0
    print x
    """}, duration=1)
    assert prints(log, 0) == ["3.5 3 -3.5", "4.5"]
    assert prints(log, 1) == ["3", "[2.0]"]


def test_print_function_makes_print_alone_print_nothing(simulate):
    # With print_function, Python 2 read `print` alone as the name of the function: no line.
    log, _ = simulate({"p.py": """\
    from __future__ import print_function
    print
    try:
        int("x")
    except ValueError, e:
        print("caught", e)
    print; print("end")
    """}, duration=1)
    assert prints(log, 0) == ["caught invalid literal for int() with base 10: 'x'", "end"]
    assert log.python2 == {"p.py"}


def test_python_2_semantics(simulate):
    program = """\
    import string, sys, time, math, itertools
    d = {"b": 2, "a": 1}
    keys = d.keys()
    keys.sort()
    print keys, d.has_key("a"), d.has_key("z"), sorted(d.iteritems()), type(d.items()).__name__
    print map(None, [1, 2], [3]), map(lambda x: x * 10, (1, 2)), filter(None, (0, 1, 2)), filter(str.isdigit, "a1b2")
    print zip("ab", [1, 2, 3]), list(itertools.izip([1], [2])), reduce(lambda a, b: a * b, [1, 2, 3, 4])
    print sorted([3, 1, 2], cmp=lambda a, b: cmp(b, a)), cmp(1, 2), cmp("b", "a")
    xs = [5, 3, 9]
    xs.sort(lambda a, b: b - a)
    print xs
    print isinstance(u"x", basestring), isinstance("x", unicode), long(3), unichr(65), 10L, 0777, 1 <> 2
    print string.letters[:3], string.uppercase[-1], string.join(["a", "b"], "-"), sys.maxint == sys.maxsize
    print math.floor(2.5), math.ceil(2), type(math.floor(1)).__name__
    print time.clock() >= 0, `[1, 2]`, oct(8)
    print 1.0/3, str(0.1 + 0.2), "%s|%r|%.2f" % (2.0/3, 0.5, 1.0/3), [0.1]
    try:
        raw_input("name? ")
    except EOFError, e:
        print "no keyboard"
    print apply(max, (1, 5, 2))
    """
    log, _ = simulate({"p.py": program}, duration=1)
    assert prints(log, 0) == [
        "['a', 'b'] True False [('a', 1), ('b', 2)] list",
        "[(1, 3), (2, None)] [10, 20] (1, 2) 12",
        "[('a', 1), ('b', 2)] [(1, 2)] 24",
        "[3, 2, 1] -1 1",
        "[9, 5, 3]",
        "True True 3 A 10 511 True",
        "abc Z a-b True",
        "2.0 2.0 float",
        "True [1, 2] 010",
        "0.333333333333 0.3 0.666666666667|0.5|0.33 [0.1]",
        "name? no keyboard",
        "5",
    ]


def test_print_statement_softspace_and_files(simulate, tmp_path):
    program = """\
    import sys
    print "x\\n",
    print "y"
    print "tab\\t",
    print "z"
    print
    print 1, "two", 3.5
    print ("a", "b")
    print >>sys.stderr, "to", "stderr"
    f = open("out.txt", "w")
    print >>f, "line", 1
    print >>f, "more",
    f.close()
    print repr(open("out.txt").read())
    print >>None, "to stdout"
    """
    log, _ = simulate({"p.py": program}, duration=1)
    assert prints(log, 0) == ["x", "y", "tab\tz", "", "1 two 3.5", "('a', 'b')", "'line 1\\nmore'",
                              "to stdout"]
    assert [line.text for line in log.logs if line.stream == "stderr" and "robocon" not in line.text] == \
        ["to stderr"]


def test_classes_keep_their_python_2_protocols(simulate):
    program = """\
    class Empty:
        def __nonzero__(self):
            return False
    class Money(object):
        def __init__(self, pence):
            self.pence = pence
        def __div__(self, n):
            return Money(self.pence / n)
        def __cmp__(self, other):
            return cmp(self.pence, other.pence)
        def __eq__(self, other):
            return self.pence == other.pence
    class Count:
        def __init__(self):
            self.n = 0
        def __iter__(self):
            return self
        def next(self):
            self.n += 1
            if self.n > 3:
                raise StopIteration
            return self.n
    print bool(Empty()), (Money(7) / 2).pence, Money(1) < Money(2), Money(3) >= Money(4), Money(5) == Money(5)
    print list(Count()), len(set([Money(1), Money(1)])), iter([4, 5]).next()
    try:
        raise ValueError("why")
    except ValueError, e:
        print e.message
    """
    log, _ = simulate({"p.py": program}, duration=1)
    # Money defines __eq__ without __hash__: Python 2 kept the identity hash, so a set holds both.
    assert prints(log, 0) == ["False 3 True False True", "[1, 2, 3] 2 4", "why"]


def test_sleep_one_half_sleeps_nothing_and_helpers_cost_no_time(simulate):
    # time.sleep(1/2) is time.sleep(0): the shortest sleep, 1 ms (SPEC 5). A loop of 1000 iterations
    # costs 1000 x 2 us; the first clock read 10 us; the division helper nothing, as `//` in Python 3.
    py2 = """\
    import time
    t0 = time.time()
    time.sleep(1/2)
    t1 = time.time()
    for i in xrange(1000):
        x = i / 2
    t2 = time.time()
    print int(round((t1 - t0) * 1e6)), int(round((t2 - t1) * 1e6))
    """
    py3 = """\
    import time
    t0 = time.time()
    time.sleep(1//2)
    t1 = time.time()
    for i in range(1000):
        x = i // 2
    t2 = time.time()
    print(int(round((t1 - t0) * 1e6)), int(round((t2 - t1) * 1e6)))
    """
    log, _ = simulate({"a.py": py2, "b.py": py3}, duration=1)
    assert prints(log, 0) == ["1010 2010"]
    assert prints(log, 1) == ["1010 2010"]


def test_implicit_relative_imports_in_a_package(simulate):
    main = """\
    import pkg.mod
    print pkg.mod.VALUE, pkg.mod.other()
    """
    mod = """\
    import sibling
    from sibling import NAME
    VALUE = sibling.NAME + "/" + NAME
    def other():
        import absolute
        return absolute.WHERE
    """
    absolute = """\
    from __future__ import absolute_import
    import sibling
    WHERE = sibling.NAME
    """
    files = {"pkg/__init__.py": "", "pkg/mod.py": mod, "pkg/sibling.py": 'NAME = "inner"\n',
             "pkg/absolute.py": absolute, "sibling.py": 'NAME = "top"\n'}
    log, _ = simulate({"main.py": main}, files=files, duration=1)
    # absolute_import: `import sibling` in pkg/absolute.py finds the top-level sibling.py.
    assert prints(log, 0) == ["inner/inner top"]


def test_a_traceback_in_a_python_2_helper_names_the_original_lines(simulate):
    helper = """\
    # a helper, in Python 2
    def split((a, b), c):
        print "splitting", a, b
        return a / b + c
    """
    main = """\
    import helper
    print "go"
    helper.split((1, 0), 2)
    """
    log, outcome = simulate({"main.py": main}, files={"helper.py": helper}, duration=1)
    error = outcome.result.robots[0].error
    assert (error.type, error.file, error.line) == ("ZeroDivisionError", "helper.py", 4)
    assert error.traceback == (
        "Traceback (most recent call last):\n"
        '  File "main.py", line 3, in <module>\n'
        "    helper.split((1, 0), 2)\n"
        '  File "helper.py", line 4, in split\n'
        "    return a / b + c\n"
        "ZeroDivisionError: integer division or modulo by zero\n")
    assert [(line.file, line.line) for line in log.logs if line.stream == "stdout"] == [("main.py", 2), ("helper.py", 3)]


def test_an_untranslatable_construct_is_one_line_and_the_match_goes_on(simulate):
    bad = """\
    import robot
    R = robot.Robot()
    print "starting"
    async = 5
    R.motors[1] = 50
    """
    good = """\
    import robot
    R = robot.Robot()
    R.motors[1] = 30
    print "fine"
    """
    log, outcome = simulate({"bad.py": bad, "good.py": good}, duration=1)
    assert [(line.stream, line.text) for line in log.logs if line.zone == 0] == [
        ("traceback", "bad.py:4: cannot run as Python 2: 'async' is a name here, but a keyword in Python 3 "
                      "(rename it to run this program)")]
    assert outcome.result.robots[0].status == "crashed" and outcome.result.robots[0].error.line == 4
    assert not events(log, "motor", 0)                 # it never ran a line
    assert prints(log, 1) == ["fine"] and events(log, "motor", 1)


def test_python_3_config_names_a_python_2_program_as_such(simulate):
    log, outcome = simulate({"p.py": 'print "hello"\n'}, duration=1,
                            robots='[[robots]]\nprogram = "p.py"\npython = 3\n')
    error = outcome.result.robots[0].error
    assert error.type == "SyntaxError" and error.line == 1
    assert error.message.startswith("Missing parentheses in call to 'print'. Did you mean print(...)? (this "
                                       'looks like a Python 2 program: set python = 2, or "auto", in its robot '
                                       "config)")


def test_python_2_config_reads_even_valid_python_3_as_python_2(simulate):
    program = "print(7/2)\nprint('a', 'b')\n"
    log, _ = simulate({"p.py": program, "q.py": program}, duration=1,
                      robots='[[robots]]\nprogram = "p.py"\npython = 2\n[[robots]]\nprogram = "q.py"\n')
    assert prints(log, 0) == ["3", "('a', 'b')"]
    assert prints(log, 1) == ["3.5", "a b"]


def test_a_python_2_match_recorded_twice_is_identical_and_verifies(tmp_path):
    program = """\
    import robot, random, time
    R = robot.Robot()
    n = 0
    while True:
        markers = R.see()
        print len(markers), random.randint(1, 6), n / 3
        R.motors[1] = R.motors[2] = 20
        n += 1
        time.sleep(0.5)
    """
    match = write_match(tmp_path, {"old.py": program}, duration=3, seed=4)
    first = run_match(load_match(match), tmp_path / "a.mcap").path.read_bytes()
    second = run_match(load_match(match), tmp_path / "b.mcap").path.read_bytes()
    assert first == second
    assert read_match(tmp_path / "a.mcap").python2 == {"old.py"}
    verdict = verify(tmp_path / "a.mcap")
    assert verdict.identical, verdict.message


def test_translation_is_deterministic_and_keeps_line_numbers():
    source = 'def f((a, b)):\n    print a,\n\n    return `a` + b\nprint "x"\n'
    first = python2.translated_source(source)
    assert first == python2.translated_source(source)
    tree, _ = python2.translate(source, "t.py")
    lines = sorted({node.lineno for node in ast.walk(tree) if isinstance(node, ast.stmt)})
    assert lines == [1, 2, 4, 5]     # the unpacking fissix inserts belongs to line 1


def test_except_targets_map_lines_only_where_they_add_one():
    from robocon.engine.python2_syntax import syntax

    named = "try:\n    x = 1 / 0\nexcept ZeroDivisionError, e:\n    print e\ny = 2\n"
    text, lines, _ = syntax(named, "t.py")
    assert text == ("try:\n    x = 1 / 0\nexcept ZeroDivisionError as e:\n    __py2_print__(None, False, e)\n"
                    "y = 2\n")
    assert lines == list(range(7))
    unpacked = "try:\n    x = 1 / 0\nexcept ValueError, (a, b):\n    print a\ny = 2\n"
    text, lines, _ = syntax(unpacked, "t.py")
    assert text.splitlines()[2:4] == ["except ValueError as xxx_todo_changeme:", "    (a, b) = xxx_todo_changeme.args"]
    # The inserted line starts with the indent of `print a`, so it takes that line (4): the code
    # after it keeps its own lines.
    assert lines == [0, 1, 2, 3, 4, 4, 5, 6]
    tree, _ = python2.translate(unpacked, "t.py")
    assert [(type(n).__name__, n.lineno) for n in ast.walk(tree) if isinstance(n, (ast.stmt, ast.excepthandler))] == [
        ("Try", 1), ("Assign", 5), ("Assign", 2), ("ExceptHandler", 3), ("Assign", 4), ("Expr", 4)]


def test_a_number_a_fixer_makes_keeps_the_line_map():
    # fix_sys_exc makes the index of sys.exc_info()[0] a NUMBER leaf holding an int; with a tuple
    # parameter the line map is made, and it counted the lines of each leaf's value as text.
    from robocon.engine.python2_syntax import syntax

    text, lines, _ = syntax("import sys\ndef f((a, b)):\n    print sys.exc_type\n", "t.py")
    assert text == ("import sys\ndef f(xxx_todo_changeme):\n    (a, b) = xxx_todo_changeme\n"
                    "    __py2_print__(None, False, sys.exc_info()[0])\n")
    assert lines == [0, 1, 2, 3, 3, 4]     # the unpacking starts with the indent of line 3


def test_the_syntax_stage_leaves_no_cycles_to_collect():
    # fissix's tree links every node to its parent and back; unlinked, it goes as soon as it is
    # dropped, without the cyclic collector (which a translation holds off).
    import gc
    import weakref

    from robocon.engine import python2_syntax

    source = "def f((a, b)):\n    print `a`,\ntry:\n    f((1, 2))\nexcept ValueError, e:\n    pass\n"
    tree = python2_syntax._parse(source, "t.py", frozenset())
    python2_syntax._tool(False).refactor_tree(tree, "t.py")
    refs = [weakref.ref(tree), weakref.ref(next(tree.leaves()))]
    gc.disable()
    try:
        python2_syntax._dismantle(tree)
        del tree
        assert [ref() for ref in refs] == [None, None]
    finally:
        gc.enable()


def test_blank_and_comment_lines_need_no_remap():
    # A blank or comment line takes the number of the code line before it: no node is on it.
    assert not python2._code_moved("x = 1\n\n# c\ny = 2\n", [0, 1, 1, 1, 4, 4])
    assert python2._code_moved("x = 1\ny = 2\n", [0, 1, 1, 2])          # line 2 holds line 1's code
    assert python2._code_moved("x = 1\r\n\r\ny = 2\r\n", [0, 1, 1, 3, 3])  # \r: every line counts
    source = "import sys\n\n# a comment\ntry:\n    x = 1 / 0\nexcept ZeroDivisionError, e:\n\n    print e\n"
    tree, _ = python2.translate(source, "t.py")
    where = {type(n).__name__: n.lineno for n in ast.walk(tree) if isinstance(n, (ast.stmt, ast.excepthandler))}
    assert where == {"Import": 1, "Try": 4, "Assign": 5, "ExceptHandler": 6, "Expr": 8}


def test_tabs_indent_as_python_2_read_them(simulate):
    # Python 2: a tab reaches the next multiple of 8 columns, so these lines are one block.
    program = "if True:\n        x = 1\n\tprint x\n"
    log, _ = simulate({"p.py": program}, duration=1)
    assert prints(log, 0) == ["1"]


def test_helpers_reach_nothing_of_the_engine(simulate):
    program = """\
    g = __py2_div__.__globals__
    mine = globals().values()
    leaks = [k for k, v in g.items() if getattr(type(v), "__module__", "").startswith("robocon")
             and not any(v is w for w in mine)]
    print leaks, __py2_div__.__code__.co_filename
    """
    log, _ = simulate({"p.py": program}, duration=1)
    assert prints(log, 0) == ["[] <python2 runtime>"]


def test_every_helper_the_translation_calls_is_defined_in_robot_space(simulate):
    log, _ = simulate({"p.py": 'print " ".join(sorted(k for k in globals() if k.startswith("__py2_")))\n'},
                      duration=1)
    assert prints(log, 0) == [" ".join(sorted(python2.HELPERS))]


@pytest.mark.parametrize("value", [4, "2", True, 2.0])
def test_the_python_key_is_validated(tmp_path, value):
    from robocon.engine.config import ConfigError
    shown = {4: "4", "2": '"2"', True: "true", 2.0: "2.0"}[value]
    match = write_match(tmp_path, {"p.py": "pass\n"}, robots=f'[[robots]]\nprogram = "p.py"\npython = {shown}\n')
    with pytest.raises(ConfigError) as err:
        load_match(match)
    assert str(err.value) == (f'{match}: [[robots]] 1: python: {shown} is not one of the choices; '
                              'allowed: 2, 3 or "auto"')


def test_the_hello2019_example_runs_as_python_2(tmp_path):
    # examples/hello2019.py, recorded as a user would: robocon record examples/hello2019.py
    from pathlib import Path

    from robocon import examples
    from robocon.engine.config import match_from_programs, with_overrides

    folder = Path(examples.path("hello2019.py")).parent
    match = with_overrides(match_from_programs(["hello2019.py"], folder), duration=2)
    log = read_match(run_match(match, tmp_path / "hello.mcap").path)
    assert log.python2 == {"hello2019.py"}
    assert prints(log, 0) == ["Hello, world! I am robot 0", "I drove for 1 second at 50 %"]
    motors = [(e.data["index"], e.data["value"], e.t_ns) for e in events(log, "motor", 0)]
    assert [(i, v) for i, v, _ in motors] == [(1, 50.0), (2, 50.0), (1, 0.0), (2, 0.0)]
    # time.sleep(3 / 2) is time.sleep(1): the motors stop one second (plus the API calls) later.
    assert 1.0e9 < motors[2][2] - motors[1][2] < 1.001e9
