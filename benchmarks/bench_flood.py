"""Benchmark: opening a match file of four print-flooding robots (issue 15), side by side.

    python benchmarks/bench_flood.py [--file FLOOD.mcap] [--keep FLOOD.mcap] [--against REV] [--rounds 1]

The file is a normal 180 s match of four robots that print as fast as they can (each hits the
print cap of 1,000,000 lines: four million lines, about 20 MB of chunks plus 64 MB of message
index). Recording it takes minutes: --keep saves it, --file reuses one. Each measurement runs in
a child process of its own: `info` (read and summarise), replay open (read and index for the
viewer, what happens before the browser is told the URL) and replay ready (open, then what the
page's first render asks: every robot's console, the event strip, a jump to the next print): its
wall time, its CPU time (steadier than wall time on a shared machine) and the child's peak
resident memory. --against REV measures the code of git revision REV too (a temporary worktree),
alternating with this tree's in the same rounds, and prints the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "benchmarks"))
from bench_record import _package_shim  # noqa: E402

WHATS = ("info", "replay open", "replay ready")
FLOOD = "import robot\nR = robot.Robot()\ni = 0\nwhile True:\n    print('flood line', i)\n    i += 1\n"

_CHILD = """
import json, resource, sys, time
start = time.perf_counter()
cpu0 = sum(resource.getrusage(resource.RUSAGE_SELF)[:2])
if sys.argv[2] == "info":
    from robocon.formats.reader import read_match
    from robocon.formats.summary import summarize
    summarize(read_match(sys.argv[1]))
else:
    from robocon.formats.reader import read_match
    from robocon.viewer.model import MatchView
    view = MatchView(read_match(sys.argv[1]))
    view.console(0, view.end_ns)
    if sys.argv[2] == "replay ready":
        # What the page's first render asks besides: every robot's console and the event strip
        # (all robots, then each), and a jump to the next print.
        from robocon.viewer import panels
        for zone in view.zones:
            view.console(zone, view.end_ns)
        for zone in [None, *view.zones]:
            panels.strip_bars(view, view.start_ns, max(view.end_ns, view.start_ns + 1), zone)
        view.next_mark(view.start_ns, None, "print")
usage = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"seconds": time.perf_counter() - start, "cpu": usage.ru_utime + usage.ru_stime - cpu0,
                  "mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "code": sys.modules["robocon.formats.reader"].__file__}))
"""


def make_flood(folder: Path) -> Path:
    (folder / "flood.py").write_text(FLOOD)
    (folder / "match.toml").write_text("duration = 180\n" + '[[robots]]\nprogram = "flood.py"\n' * 4)
    subprocess.run([sys.executable, "-m", "robocon", "record", "--match", "match.toml", "-q", "-o", "flood.mcap"],
                   cwd=folder, check=True, stdout=subprocess.DEVNULL)
    return folder / "flood.mcap"


def measure(path: Path, what: str, shim: Path | None) -> dict:
    env = dict(os.environ)
    if shim is not None:
        env["PYTHONPATH"] = str(shim)
    done = subprocess.run([sys.executable, "-P", "-c", _CHILD, str(path), what], env=env, check=True,
                          capture_output=True, text=True, cwd=path.parent)
    return json.loads(done.stdout)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--file", type=Path, help="A four-flooder match file to reuse.")
    parser.add_argument("--keep", type=Path, help="Where to save the four-flooder file made.")
    parser.add_argument("--against", metavar="REV", help="Also measure the code of this git revision.")
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        path = args.file.resolve() if args.file else make_flood(tmp)
        if args.keep and not args.file:
            args.keep.write_bytes(path.read_bytes())
        trees = {"this tree": None}
        if args.against:
            tree = tmp / "against"
            subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "-q", str(tree), args.against],
                           check=True)
            trees[args.against] = _package_shim(tree, tmp / "shim")
        try:
            runs = {(name, what): [] for name in trees for what in WHATS}
            for _ in range(args.rounds):
                for what in WHATS:
                    for name, shim in trees.items():
                        runs[name, what].append(measure(path, what, shim))
        finally:
            if args.against:
                subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tmp / "against")],
                               check=True)
        print(f"{path.name}: {path.stat().st_size / 1e6:.1f} MB")
        for what in WHATS:
            for name in trees:
                rs = runs[name, what]
                print(f"{what:<12} {name:<14} {statistics.median(r['seconds'] for r in rs):7.2f} s "
                      f"({statistics.median(r['cpu'] for r in rs):6.2f} s CPU) "
                      f"{max(r['mb'] for r in rs):7.0f} MB peak   (targets: < 3 s, < 500 MB)")
            if args.against:
                this, rev = runs["this tree", what], runs[args.against, what]
                ts = statistics.median(r["seconds"] for r in this) / statistics.median(r["seconds"] for r in rev)
                tc = statistics.median(r["cpu"] for r in this) / statistics.median(r["cpu"] for r in rev)
                tm = max(r["mb"] for r in this) / max(r["mb"] for r in rev)
                print(f"{what:<12} this / {args.against:<7} time {ts:.3f}x   CPU {tc:.3f}x   memory {tm:.3f}x")


if __name__ == "__main__":
    main()
