"""Benchmark: `verify` of the 180 s demo against recording it, side by side.

    python benchmarks/bench_verify.py [--rounds 3]

Each round records the demo (run_match, in this process) and then verifies that file (read it,
lay out its sources, re-simulate, compare); rounds alternate the two so both see the same machine
load, and the figures are medians. Runs under PYTHONHASHSEED=0, as `robocon record` and `robocon
verify` do (it re-executes itself if needed). Target: verify at most 1.2x record.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from robocon import examples
from robocon.engine.config import load_match
from robocon.engine.match import run_match
from robocon.verify import verify


def main():
    if os.environ.get("PYTHONHASHSEED") != "0":
        os.execve(sys.executable, [sys.executable, *sys.argv], dict(os.environ, PYTHONHASHSEED="0"))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    match = load_match(examples.path("demo.toml"))
    records, verifies = [], []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "demo.mcap"
        for _ in range(args.rounds):
            start = time.perf_counter()
            run_match(match, out)
            records.append(time.perf_counter() - start)
            start = time.perf_counter()
            verdict = verify(out)
            verifies.append(time.perf_counter() - start)
            if not verdict.identical:
                sys.exit(f"the demo does not verify:\n{verdict.message}")
        size = out.stat().st_size
    record, again = statistics.median(records), statistics.median(verifies)
    print(f"match                  {match.duration:.0f} s simulated, {len(match.robots)} robots, "
          f"{size / 1e6:.2f} MB file")
    print(f"record (median of {args.rounds})   {record:.3f} s")
    print(f"verify (median of {args.rounds})   {again:.3f} s   identical")
    print(f"verify / record        {again / record:.2f}x                  target <= 1.2x")


if __name__ == "__main__":
    main()
