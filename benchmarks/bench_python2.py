"""Benchmark: loading a 500-line Python 2 program, and the demo's record time against another revision.

    python benchmarks/bench_python2.py [--rounds 9] [--against REV --demo-rounds 3]

Load: what the sandbox does for a Python 2 module under python = "auto" (try Python 3, translate
as Python 2, instrument, compile), on a generated 500-line program full of Python 2 constructs,
timed per round; the figure is the median (target under 100 ms), beside the same work for the
program's Python 3 twin (parse, instrument, compile) measured in the same rounds.

--against REV: the demo's 180 s recording with this tree and with git revision REV (exported with
`git archive` into a temporary folder and installed into its own virtual environment), in alternating
rounds in child processes so both see the same machine load; medians and their ratio.
"""

from __future__ import annotations

import argparse
import ast
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from robocon.engine import python2
from robocon.engine.instrument import compile_tree

ROOT = Path(__file__).resolve().parent.parent

BLOCK = '''\
def step_{n}(markers, speed):
    """Block {n}: a 2019-style helper."""
    total = 0
    for i in xrange(len(markers) / 2):
        total += markers[i] / 2
    counts = {{}}
    for m in markers:
        if counts.has_key(m):
            counts[m] += 1
        else:
            counts[m] = 1
    for k, v in sorted(counts.iteritems()):
        print "marker", k, "seen", v, "times",
    print
    best = sorted(counts.keys(), cmp=lambda a, b: cmp(counts[b], counts[a]))
    try:
        ratio = float(total) / speed
    except ZeroDivisionError, e:
        print >>sys.stderr, "no speed:", e
        ratio = 0.0
    print "step {n}: %s %d %.2f" % (`best[:3]`, round(ratio), ratio)
    return map(lambda x: x * 2, filter(None, best)) + range(3)

'''


def python2_program(lines: int = 500) -> str:
    """A Python 2 program of about `lines` lines, built from BLOCK."""
    head = "import sys, time, string\nimport robot\n\n"
    tail = "R = robot.Robot()\nprint step_0([1, 2, 2, 3], 4)\n"
    text, n = head, 0
    while text.count("\n") + BLOCK.count("\n") + tail.count("\n") <= lines:
        text += BLOCK.format(n=n)
        n += 1
    text += tail
    return text + "pass\n" * (lines - text.count("\n"))


def python3_twin(source: str) -> str:
    """The program as Python 3 text (what the translation gives), for the side-by-side figure."""
    return ast.unparse(python2.translate(source, "bench.py")[0])


def load_python2(source: str) -> float:
    start = time.perf_counter()
    version, tree, _ = python2.choose(source, "bench.py", "auto")
    compile_tree(tree, "bench.py")
    assert version == 2
    return time.perf_counter() - start


def load_python3(source: str) -> float:
    start = time.perf_counter()
    version, tree, _ = python2.choose(source, "bench.py", "auto")
    compile_tree(tree, "bench.py")
    assert version == 3
    return time.perf_counter() - start


def _record_demo_in(python: str, cwd: Path) -> float:
    code = ("import sys, tempfile, time, pathlib\n"
            "from robocon import examples\n"
            "from robocon.engine.config import load_match\n"
            "from robocon.engine.match import run_match\n"
            "match = load_match(examples.path('demo.toml'))\n"
            "with tempfile.TemporaryDirectory() as tmp:\n"
            "    start = time.perf_counter()\n"
            "    run_match(match, pathlib.Path(tmp) / 'demo.mcap')\n"
            "    print(time.perf_counter() - start)\n")
    out = subprocess.run([python, "-c", code], cwd=cwd, check=True, capture_output=True, text=True,
                         env={"PYTHONHASHSEED": "0", "PATH": "/usr/bin:/bin"})
    return float(out.stdout.strip().splitlines()[-1])


def against(rev: str, rounds: int) -> None:
    with tempfile.TemporaryDirectory(prefix="robocon-bench-") as tmp:
        tree, venv = Path(tmp) / "tree", Path(tmp) / "venv"
        tree.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run([str(venv / "bin" / "pip"), "install", "-q", str(tree)], check=True)
        mine, theirs = [], []
        for _ in range(rounds):
            theirs.append(_record_demo_in(str(venv / "bin" / "python"), Path(tmp)))
            mine.append(_record_demo_in(sys.executable, Path(tmp)))
    a, b = statistics.median(theirs), statistics.median(mine)
    print(f"demo record at {rev:<12} {a:.3f} s (median of {rounds})")
    print(f"demo record, this tree   {b:.3f} s")
    print(f"this tree / {rev:<12} {b / a:.3f}x")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--against", metavar="REV", help="also time the demo against this git revision")
    parser.add_argument("--demo-rounds", type=int, default=3)
    args = parser.parse_args()
    source = python2_program()
    twin = python3_twin(source)
    load_python2(source)            # the first call imports fissix and builds its tables
    py2, py3 = [], []
    for _ in range(args.rounds):
        py2.append(load_python2(source))
        py3.append(load_python3(twin))
    a, b = statistics.median(py2), statistics.median(py3)
    print(f"program                  {source.count(chr(10))} lines of Python 2")
    print(f"load as Python 2         {a * 1000:.1f} ms (median of {args.rounds})   target < 100 ms")
    print(f"load its Python 3 twin   {b * 1000:.1f} ms")
    print(f"Python 2 / Python 3      {a / b:.1f}x")
    if args.against:
        against(args.against, args.demo_rounds)


if __name__ == "__main__":
    main()
