"""Benchmark: loading a 500-line Python 2 program, and the demo's record time against another revision.

    python benchmarks/bench_python2.py [--processes 7] [--against REV [--demo-rounds 3]]

What is timed is what the sandbox does for a Python 2 module under python = "auto" (try Python 3,
translate as Python 2, instrument, compile), on a generated 500-line program full of Python 2
constructs. Each figure is the median over new processes, each of which first imports what
`robocon record` has imported when it loads a program (robocon.engine.match), then loads the
program once (the first load: it imports fissix and builds its fixers when the translation is
not in the cache) and again a few times (the loads after it, in the same process):

- the first load, the translation not in the cache (but fissix's grammar tables there, as on any
  machine that has run robocon once): the issue's figure, target under 100 ms;
- the first load with no cache at all (a read-only home: the grammar tables built in memory),
  and the loads after it, each translated afresh;
- the first load with the translation in the cache (engine/python2_cache.py);
- the same program's Python 3 twin (parse, instrument, compile), for scale.

--against REV: the same rows for git revision REV too (exported with `git archive` into a
temporary folder and installed into its own virtual environment), the processes of the two trees
in alternation so that both see the same machine load, with the ratios; then the demo's 180 s
recording, likewise.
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
from pathlib import Path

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
    from robocon.engine import python2

    return ast.unparse(python2.translate(source, "bench.py")[0])


# One process: what record has imported, then the first load, then `rounds` more.
_LOAD_IN_A_PROCESS = """\
import json, statistics, sys, time
import robocon.engine.match          # what `robocon record` has imported when it loads a program
from robocon.engine import python2
from robocon.engine.instrument import compile_tree
source, rounds, version = open(sys.argv[1]).read(), int(sys.argv[2]), int(sys.argv[3])
def load():
    start, cpu = time.perf_counter(), time.process_time()
    found, tree, _ = python2.choose(source, "bench.py", "auto")
    compile_tree(tree, "bench.py")
    assert found == version, found
    return time.perf_counter() - start, time.process_time() - cpu
first = load()
after = [load() for _ in range(rounds)]
print(json.dumps([first, [statistics.median(a[0] for a in after), statistics.median(a[1] for a in after)]]))
"""

# (key, label, whether the loads after the first mean anything: after a miss they are hits)
_ROWS = (("cold", "first load, not in the cache (the figure)", False),
         ("none", "first load, no cache at all", True),
         ("warm", "first load, found in the cache", True),
         ("twin", "its Python 3 twin: first load", True))
_AFTER = {"none": "  loads after it, each afresh", "warm": "  loads after it", "twin": "  loads after it"}


def _load_in(python: str, cwd: Path, program: Path, version: int, cache_dir: str, rounds: int = 5) -> list[float]:
    env = {"PYTHONHASHSEED": "0", "PATH": "/usr/bin:/bin", "HOME": os.path.expanduser("~"),
           "ROBOCON_CACHE_DIR": cache_dir}
    out = subprocess.run([python, "-c", _LOAD_IN_A_PROCESS, str(program), str(rounds), str(version)], cwd=cwd,
                         check=True, capture_output=True, text=True, env=env)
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


def _install(rev: str, tmp: Path) -> str:
    """A Python with robocon at git revision `rev` installed (in a virtual environment in tmp)."""
    tree, venv = tmp / "tree", tmp / "venv"
    tree.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    subprocess.run([str(venv / "bin" / "pip"), "install", "-q", str(tree)], check=True)
    return str(venv / "bin" / "python")


def measure(pythons: dict[str, str], tmp: Path, processes: int) -> dict[str, dict[str, list]]:
    """{tree: {row: [[first, after], ...]}}: `processes` new processes per tree and row, the
    trees in alternation."""
    source = python2_program()
    program, twin = tmp / "program.py", tmp / "twin.py"
    program.write_text(source)
    twin.write_text(python3_twin(source))
    folders = {}
    for name, python in pythons.items():
        cold, warm = tmp / f"{name}-cold", tmp / f"{name}-warm"
        for folder in (cold, warm):      # fissix's grammar tables in both; the translation in warm
            _load_in(python, tmp, program, 2, str(folder), 1)
        folders[name] = {"cold": str(cold), "warm": str(warm), "none": "", "twin": str(warm)}
    runs: dict[str, dict[str, list]] = {name: {key: [] for key, _, _ in _ROWS} for name in pythons}
    for _ in range(processes):
        for key, _, _ in _ROWS:
            for name, python in pythons.items():
                if key == "cold":
                    shutil.rmtree(Path(folders[name]["cold"]) / "python2", ignore_errors=True)
                path, version = (twin, 3) if key == "twin" else (program, 2)
                runs[name][key].append(_load_in(python, tmp, path, version, folders[name][key]))
    return runs


def report(runs: dict[str, dict[str, list]], processes: int, lines: int) -> None:
    """The medians: elapsed time, and the process's CPU time (less moved by the machine's load)."""
    names = list(runs)
    print(f"Loading a {lines}-line Python 2 program, each in a new process; medians of {processes} processes")
    for what, index in (("elapsed", 0), ("CPU time", 1)):
        print(f"{what:<46}" + "".join(f"{name:>14}" for name in names) + ("       ratio" if len(names) == 2 else ""))

        def row(label, values):
            cells = "".join(f"{v * 1000:>11.1f} ms" for v in values)
            ratio = f"{values[1] / values[0]:>11.2f}x" if len(values) == 2 else ""
            print(f"  {label:<44}{cells}{ratio}")

        for key, label, after in _ROWS:
            row(label, [statistics.median(r[0][index] for r in runs[name][key]) for name in names])
            if after:
                row(_AFTER[key], [statistics.median(r[1][index] for r in runs[name][key]) for name in names])
    figure = statistics.median(r[0][0] for r in runs[names[-1]]["cold"])
    print(f"the figure, this tree: {figure * 1000:.1f} ms elapsed (target < 100 ms)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--processes", type=int, default=7, help="new processes per tree and row")
    parser.add_argument("--against", metavar="REV", help="also time the loads and the demo at this git revision")
    parser.add_argument("--demo-rounds", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="robocon-bench-") as tmp:
        tmp = Path(tmp)
        pythons = {}
        if args.against:
            (tmp / "rev").mkdir()
            pythons[f"at {args.against}"[:13]] = _install(args.against, tmp / "rev")
        pythons["this tree"] = sys.executable
        runs = measure(pythons, tmp, args.processes)
        report(runs, args.processes, python2_program().count("\n"))
        if args.against:
            theirs, mine = [], []
            for _ in range(args.demo_rounds):
                theirs.append(_record_demo_in(pythons[next(iter(pythons))], tmp))
                mine.append(_record_demo_in(sys.executable, tmp))
            a, b = statistics.median(theirs), statistics.median(mine)
            print(f"demo record at {args.against:<12} {a:.3f} s (median of {args.demo_rounds})")
            print(f"demo record, this tree   {b:.3f} s")
            print(f"this tree / {args.against:<12} {b / a:.3f}x")


if __name__ == "__main__":
    main()
