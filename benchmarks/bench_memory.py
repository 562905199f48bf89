"""Benchmark: what each robot's memory account costs, recording the demo with and without it.

    python benchmarks/bench_memory.py [--rounds 3] [--memory-limit 2048]

`robocon record` keeps an account of each robot's memory (engine/memory.py): around every
turn it reads the process's size and sets its cap twice. Rounds alternate the demo recorded
without an account (run_match's default) and with one (the record command's default limit), in
this process, so both see the same machine load; the figures are medians.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from robocon import examples
from robocon.engine import scheduler
from robocon.engine.config import load_match
from robocon.engine.match import run_match


def record(match, out: Path, memory_limit) -> tuple[float, int]:
    """(seconds, robot turns) of one recording of `match`."""
    turns = [0]
    real = scheduler.RobotContext.pause

    def counted(ctx):
        turns[0] += 1
        real(ctx)

    scheduler.RobotContext.pause = counted
    try:
        start = time.perf_counter()
        run_match(match, out, memory_limit=memory_limit)
        return time.perf_counter() - start, turns[0]
    finally:
        scheduler.RobotContext.pause = real


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--memory-limit", type=int, default=2048, help="megabytes, as for robocon record")
    args = parser.parse_args()
    match = load_match(examples.path("demo.toml"))
    limit = args.memory_limit * 1024**2
    plain, accounted = [], []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "demo.mcap"
        for _ in range(args.rounds):
            plain.append(record(match, out, None))
            unaccounted_bytes = out.read_bytes()
            accounted.append(record(match, out, limit))
            assert out.read_bytes() == unaccounted_bytes, "the account changed the match file"
    p, a = statistics.median(s for s, _ in plain), statistics.median(s for s, _ in accounted)
    turns = accounted[0][1]
    print(f"demo record, no memory account   {p:.3f} s")
    print(f"demo record, memory account      {a:.3f} s   ({args.memory_limit} MB shared by {len(match.robots)} robots)")
    print(f"accounted / not                  {a / p:.3f}x   (medians of {args.rounds}; "
          f"{turns} turns paused, {(a - p) / turns * 1e6:+.1f} us each)")


if __name__ == "__main__":
    main()
