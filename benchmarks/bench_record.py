"""Benchmark: recording the 180 s demo against the physics-only floor, side by side.

    python benchmarks/bench_record.py [--rounds 3]

The floor is the same pymunk scene (standard arena, the demo's four robots) with every robot
driving (wheel targets set every step), stepped for 180 s, with no programs, no vision and no
log. Rounds alternate floor and demo so both see the same machine load; the figures are medians.
Peak memory is the whole `robocon record` process's maximum resident set, in a child process.
"""

from __future__ import annotations

import argparse
import math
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


def peak_memory_mb(out: Path) -> float:
    subprocess.run([sys.executable, "-m", "robocon", "record", "-q", "-o", str(out)], check=True,
                   stdout=subprocess.DEVNULL)
    return resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    match = load_match(examples.path("demo.toml"))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "demo.mcap"
        floors, demos = [], []
        for _ in range(args.rounds):
            floors.append(physics_floor(match))
            demos.append(record_demo(match, out))
        size = out.stat().st_size
        memory = peak_memory_mb(Path(tmp) / "mem.mcap")
    floor, demo = statistics.median(floors), statistics.median(demos)
    print(f"match length           {match.duration:.0f} s simulated, {len(match.robots)} robots")
    print(f"physics floor          {floor:.3f} s  ({match.duration / floor:.0f}x real time)")
    print(f"demo record            {demo:.3f} s  ({match.duration / demo:.0f}x real time)   target >= 150x")
    print(f"demo / floor           {demo / floor:.2f}x                      target <= 4x")
    print(f"peak memory (process)  {memory:.0f} MB                     target < 300 MB")
    print(f"match file             {size / 1e6:.2f} MB                    target < 2 MB")


if __name__ == "__main__":
    main()
