"""Benchmark: loading a 500-line Python 2 program, and the demo's record time against another revision.

    python benchmarks/bench_python2.py [--rounds 9] [--against REV --demo-rounds 3]

Load: what the sandbox does for a Python 2 module under python = "auto" (try Python 3, translate
as Python 2, instrument, compile), on a generated 500-line program full of Python 2 constructs,
timed per round; the figures are medians (target under 100 ms): translated afresh (no cache) and
found in the translation cache (engine/python2_cache.py), beside the same work for the program's
Python 3 twin (parse, instrument, compile) measured in the same rounds.

--against REV: the same load with this tree and with git revision REV (exported with `git archive`
into a temporary folder and installed into its own virtual environment), each in a new process as
`robocon record` does it: the first load of the process (fissix imported on a cache miss) and
the median of the loads after it; this tree with no cache and with a warm one; then the demo's
180 s recording. Rounds alternate between the trees in child processes, so that all see the same
machine load; medians and their ratios.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from robocon.engine import python2, python2_cache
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


def load_python2(source: str, cache: python2_cache.TranslationCache) -> float:
    start = time.perf_counter()
    version, tree, _ = python2.choose(source, "bench.py", "auto", cache=cache)
    compile_tree(tree, "bench.py")
    assert version == 2
    return time.perf_counter() - start


def load_python3(source: str) -> float:
    start = time.perf_counter()
    version, tree, _ = python2.choose(source, "bench.py", "auto")
    compile_tree(tree, "bench.py")
    assert version == 3
    return time.perf_counter() - start


# One process's loads: the first (with the imports a miss needs), then `rounds` more.
_LOAD_IN_A_PROCESS = """\
import json, statistics, sys, time
source, rounds = open(sys.argv[1]).read(), int(sys.argv[2])
from robocon.engine import python2
from robocon.engine.instrument import compile_tree
def load():
    start = time.perf_counter()
    version, tree, _ = python2.choose(source, "bench.py", "auto")
    compile_tree(tree, "bench.py")
    assert version == 2
    return time.perf_counter() - start
first = load()
print(json.dumps([first, statistics.median(load() for _ in range(rounds))]))
"""


_LOAD_ROWS = (("theirs", "at {rev}"), ("cold", "this tree, this source not yet in the cache"),
              ("none", "this tree, no cache at all"), ("warm", "this tree, the source in the cache"))


def _load_in(python: str, cwd: Path, program: Path, rounds: int, cache_dir: str) -> list[float]:
    env = {"PYTHONHASHSEED": "0", "PATH": "/usr/bin:/bin", "HOME": os.path.expanduser("~"),
           "ROBOCON_CACHE_DIR": cache_dir}
    out = subprocess.run([python, "-c", _LOAD_IN_A_PROCESS, str(program), str(rounds)], cwd=cwd, check=True,
                         capture_output=True, text=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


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


def against(rev: str, rounds: int, load_rounds: int) -> None:
    with tempfile.TemporaryDirectory(prefix="robocon-bench-") as tmp:
        tree, venv = Path(tmp) / "tree", Path(tmp) / "venv"
        tree.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run([str(venv / "bin" / "pip"), "install", "-q", str(tree)], check=True)
        theirs_python = str(venv / "bin" / "python")
        program, cold, warm = Path(tmp) / "program.py", Path(tmp) / "cold", Path(tmp) / "warm"
        program.write_text(python2_program())
        for folder in (cold, warm):      # fissix's grammar tables in both; the translation in warm
            _load_in(sys.executable, Path(tmp), program, 1, str(folder))
        loads: dict[str, list] = {key: [] for key, _ in _LOAD_ROWS}
        for _ in range(load_rounds):
            loads["theirs"].append(_load_in(theirs_python, Path(tmp), program, 5, ""))
            shutil.rmtree(cold / "python2")
            loads["cold"].append(_load_in(sys.executable, Path(tmp), program, 5, str(cold)))
            loads["none"].append(_load_in(sys.executable, Path(tmp), program, 5, ""))
            loads["warm"].append(_load_in(sys.executable, Path(tmp), program, 5, str(warm)))
        mine, theirs = [], []
        for _ in range(rounds):
            theirs.append(_record_demo_in(theirs_python, Path(tmp)))
            mine.append(_record_demo_in(sys.executable, Path(tmp)))
    first = {k: statistics.median(v[0] for v in runs) for k, runs in loads.items()}
    again = {k: statistics.median(v[1] for v in runs) for k, runs in loads.items()}
    print(f"Python 2 load, each in a new process; medians of {load_rounds} processes per row, in alternation")
    print(f"{'':<44}{'first load':>12}{'ratio':>8}{'loads after':>13}{'ratio':>8}")
    for key, label in _LOAD_ROWS:
        label = label.format(rev=rev)
        after = "" if key == "cold" else f"{again[key] * 1000:>10.1f} ms{again[key] / again['theirs']:>7.2f}x"
        print(f"{label:<44}{first[key] * 1000:>9.1f} ms{first[key] / first['theirs']:>7.2f}x{after}")
    a, b = statistics.median(theirs), statistics.median(mine)
    print(f"demo record at {rev:<12} {a:.3f} s (median of {rounds})")
    print(f"demo record, this tree   {b:.3f} s")
    print(f"this tree / {rev:<12} {b / a:.3f}x")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--against", metavar="REV", help="also time loads and the demo against this git revision")
    parser.add_argument("--demo-rounds", type=int, default=3)
    parser.add_argument("--process-rounds", type=int, default=5, help="processes per tree for --against")
    args = parser.parse_args()
    source = python2_program()
    twin = python3_twin(source)
    with tempfile.TemporaryDirectory(prefix="robocon-bench-cache-") as tmp:
        cold, warm = python2_cache.NONE, python2_cache.TranslationCache(Path(tmp))
        load_python2(source, cold)      # the first call imports fissix and builds its tables
        load_python2(source, warm)      # ... and this one fills the cache
        py2, hit, py3 = [], [], []
        for _ in range(args.rounds):
            py2.append(load_python2(source, cold))
            hit.append(load_python2(source, warm))
            py3.append(load_python3(twin))
    a, c, b = statistics.median(py2), statistics.median(hit), statistics.median(py3)
    print(f"program                  {source.count(chr(10))} lines of Python 2")
    print(f"load as Python 2         {a * 1000:.1f} ms (median of {args.rounds}, translated afresh)   target < 100 ms")
    print(f"  found in the cache     {c * 1000:.1f} ms")
    print(f"load its Python 3 twin   {b * 1000:.1f} ms")
    print(f"Python 2 / Python 3      {a / b:.1f}x afresh, {c / b:.1f}x from the cache")
    if args.against:
        against(args.against, args.demo_rounds, args.process_rounds)


if __name__ == "__main__":
    main()
