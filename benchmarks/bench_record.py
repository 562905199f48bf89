"""Benchmark: recording the 180 s demo against the physics-only floor, side by side.

    python benchmarks/bench_record.py [--rounds 3] [--against REV]

"demo record" is run_match in this process; "robocon record" is the whole command as a user runs
it (three processes: the simulation streams the file to the recording process, which writes it),
start-up included.
The floor is the same pymunk scene (standard arena, the demo's four robots) with every robot
driving (wheel targets set every step), stepped for 180 s, with no programs, no vision and no
log. Rounds alternate floor and demo so both see the same machine load; the figures are medians.
Peak memory is the whole `robocon record` process's maximum resident set, in a child process.

--against REV also records the demo with the code of git revision REV (checked out into a
temporary worktree), alternating with this tree's in the same rounds, each in a child process of
its own, and prints the record-time and file-size ratios of this tree to REV.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from robocon import examples
from robocon.engine.config import load_match
from robocon.engine.match import run_match
from robocon.engine.physics import World
from robocon.formats.units import STEPS_PER_SECOND


def physics_floor(match) -> float:
    world = World(match.arena, [(r.zone, r.config) for r in match.robots])
    n = len(match.robots)
    steps = round(match.duration * STEPS_PER_SECOND)
    start = time.perf_counter()
    for step in range(steps):
        phase = step / STEPS_PER_SECOND
        for i in range(n):
            left = 0.4 * math.sin(phase * 0.7 + i)
            world.set_wheels(i, left, 0.4 * math.cos(phase * 0.5 + i))
        world.step()
        world.poses()
    return time.perf_counter() - start


def record_demo(match, out: Path) -> float:
    start = time.perf_counter()
    run_match(match, out)
    return time.perf_counter() - start


# A child that records the demo with whichever `robocon` its sys.path finds first and prints
# {"seconds": record time, "bytes": file size, "code": the engine file it ran}.
_CHILD = """
import json, sys, time
from pathlib import Path
from robocon import examples
from robocon.engine.config import load_match
from robocon.engine.match import run_match
match = load_match(examples.path("demo.toml"))
out = Path(sys.argv[1])
start = time.perf_counter()
run_match(match, out)
print(json.dumps({"seconds": time.perf_counter() - start, "bytes": out.stat().st_size,
                  "code": sys.modules["robocon.engine.match"].__file__}))
"""
REPO = Path(__file__).resolve().parent.parent


def _package_shim(tree: Path, into: Path) -> Path:
    """A folder holding `robocon` as `tree` installs it (pyproject's package-dir map, as links),
    to put first on a child's sys.path."""
    package = into / "robocon"
    package.mkdir(parents=True)
    for item in (tree / "robocon").iterdir():
        (package / item.name).symlink_to(item)
    for name in ("engine", "robot", "formats", "viewer", "configs", "examples"):
        (package / name).symlink_to(tree / name)
    return into


def record_with(path_dir: Path | None, out: Path) -> dict:
    env = dict(os.environ)
    if path_dir is not None:
        env["PYTHONPATH"] = str(path_dir)
    # -P and a neutral folder: the current folder (a checkout holding robocon/) must not come first.
    done = subprocess.run([sys.executable, "-P", "-c", _CHILD, str(out)], env=env, check=True,
                          capture_output=True, text=True, cwd=out.parent)
    return json.loads(done.stdout)


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def command_with(path_dir: Path | None, out: Path) -> tuple[float, float]:
    """(seconds, CPU seconds) the whole `robocon record` of the demo takes with that code,
    start-up included. The CPU time is all its processes' (each waits for those it starts): on a
    loaded machine it says what the processes cost better than the wall clock does."""
    env = dict(os.environ)
    if path_dir is not None:
        env["PYTHONPATH"] = str(path_dir)
    cpu = _children_cpu()
    start = time.perf_counter()
    subprocess.run([sys.executable, "-P", "-m", "robocon", "record", "-q", "-o", str(out)], env=env, check=True,
                   stdout=subprocess.DEVNULL, cwd=out.parent)
    seconds = time.perf_counter() - start
    out.unlink()
    return seconds, _children_cpu() - cpu


def compare(rev: str, rounds: int, tmp: Path) -> None:
    """Record the demo with REV's code and this tree's, alternating, and print the ratios."""
    tree = tmp / "against"
    subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "-q", str(tree), rev], check=True)
    try:
        shim = _package_shim(tree, tmp / "shim")
        runs = {"this": [], rev: []}
        commands = {"this": [], rev: []}
        for _ in range(rounds):
            runs[rev].append(record_with(shim, tmp / "against.mcap"))
            runs["this"].append(record_with(None, tmp / "this.mcap"))
            commands[rev].append(command_with(shim, tmp / "against-command.mcap"))
            commands["this"].append(command_with(None, tmp / "this-command.mcap"))
    finally:
        subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)], check=True)
    assert all(r["code"].startswith(str(shim)) for r in runs[rev]), "REV's run did not use REV's code"
    assert not any(r["code"].startswith(str(shim)) for r in runs["this"])
    this_s = statistics.median(r["seconds"] for r in runs["this"])
    rev_s = statistics.median(r["seconds"] for r in runs[rev])
    this_b, rev_b = runs["this"][-1]["bytes"], runs[rev][-1]["bytes"]
    print(f"demo record, {rev:<14} {rev_s:.3f} s   file {rev_b / 1e6:.3f} MB")
    print(f"demo record, this tree     {this_s:.3f} s   file {this_b / 1e6:.3f} MB")
    print(f"this / {rev:<19} time {this_s / rev_s:.3f}x   size {this_b / rev_b:.3f}x   (medians of {rounds})")
    this_c, rev_c = (statistics.median(c[0] for c in commands[k]) for k in ("this", rev))
    this_u, rev_u = (statistics.median(c[1] for c in commands[k]) for k in ("this", rev))
    print(f"robocon record, {rev:<11} {rev_c:.3f} s   CPU {rev_u:.3f} s   (the whole command, start-up included)")
    print(f"robocon record, this tree  {this_c:.3f} s   CPU {this_u:.3f} s")
    print(f"this / {rev:<19} time {this_c / rev_c:.3f}x   CPU {this_u / rev_u:.3f}x")


def record_command(out: Path) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "robocon", "record", "-q", "-o", str(out)], check=True,
                   stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def peak_memory_mb(out: Path) -> float:
    subprocess.run([sys.executable, "-m", "robocon", "record", "-q", "-o", str(out)], check=True,
                   stdout=subprocess.DEVNULL)
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--against", metavar="REV", help="Also compare with the code of this git revision.")
    args = parser.parse_args()
    match = load_match(examples.path("demo.toml"))
    if args.against:
        with tempfile.TemporaryDirectory() as tmp:
            compare(args.against, args.rounds, Path(tmp))
        return
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "demo.mcap"
        floors, demos, commands = [], [], []
        for _ in range(args.rounds):
            floors.append(physics_floor(match))
            demos.append(record_demo(match, out))
            commands.append(record_command(Path(tmp) / "command.mcap"))
            (Path(tmp) / "command.mcap").unlink()
        size = out.stat().st_size
        memory = peak_memory_mb(Path(tmp) / "mem.mcap")
    floor, demo, command = statistics.median(floors), statistics.median(demos), statistics.median(commands)
    print(f"match length           {match.duration:.0f} s simulated, {len(match.robots)} robots")
    print(f"physics floor          {floor:.3f} s  ({match.duration / floor:.0f}x real time)")
    print(f"demo record            {demo:.3f} s  ({match.duration / demo:.0f}x real time)   target >= 150x")
    print(f"demo / floor           {demo / floor:.2f}x                      target <= 4x")
    print(f"robocon record         {command:.3f} s  ({command / demo:.2f}x demo record: start-up and processes)")
    print(f"peak memory (process)  {memory:.0f} MB                     target < 300 MB")
    print(f"match file             {size / 1e6:.2f} MB                    target < 2 MB")


if __name__ == "__main__":
    main()
