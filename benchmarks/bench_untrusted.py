"""Benchmark: what --untrusted costs, recording the demo with and without it, side by side.

    python benchmarks/bench_untrusted.py [--rounds 3]

With --untrusted every private attribute a program reads (`self._x`) and every attribute it sets
goes through a check (engine/untrusted.py), and its modules are copies of its own. Rounds
alternate the demo recorded as it is and with `untrusted = true`, in this process; the figures
are medians. The robots' output must be the same both ways.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import tempfile
import time
from pathlib import Path

from robocon import examples
from robocon.engine.config import load_match
from robocon.engine.match import run_match
from robocon.formats.reader import read_match


def record(match, out: Path) -> float:
    start = time.perf_counter()
    run_match(match, out)
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    match = load_match(examples.path("demo.toml"))
    untrusted = dataclasses.replace(match, untrusted=True)
    plain, guarded = [], []
    with tempfile.TemporaryDirectory() as tmp:
        a, b = Path(tmp) / "a.mcap", Path(tmp) / "b.mcap"
        for _ in range(args.rounds):
            plain.append(record(match, a))
            guarded.append(record(untrusted, b))
        logs = [[(line.t_ns, line.zone, line.text) for line in read_match(path).logs] for path in (a, b)]
        assert logs[0] == logs[1], "the robots' output differs with --untrusted"
    p, g = statistics.median(plain), statistics.median(guarded)
    print(f"demo record               {p:.3f} s")
    print(f"demo record, --untrusted  {g:.3f} s")
    print(f"untrusted / not           {g / p:.3f}x   (medians of {args.rounds})")


if __name__ == "__main__":
    main()
