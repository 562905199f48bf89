"""Benchmark: `robocon export` of the 180 s demo against `robocon info` of the same file.

    python benchmarks/bench_export.py [FILE] [--rounds 5]

Both commands run as a user types them (a fresh `python -m robocon` process each, imports
included), alternating round by round so that both see the same machine load; the figures are
medians. Without FILE it records the bundled demo (four robots, 180 s) into a temporary folder
first. Also reported: the page's size, and the time of export_html alone, in this process.
Targets (issue 13): the demo's page under 10 MB, its export under 5 s.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def demo_file(folder: Path) -> Path:
    """Record the demo match (the engine is used here only, never by the export)."""
    from robocon import examples
    from robocon.engine.config import load_match
    from robocon.engine.match import run_match

    return Path(run_match(load_match(examples.path("demo.toml")), folder / "demo.mcap").path)


def timed(args: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "robocon", *args], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(args.file) if args.file else demo_file(Path(tmp))
        page = Path(tmp) / "page.html"
        exports, infos = [], []
        for _ in range(args.rounds):
            exports.append(timed(["export", str(path), "-o", str(page)]))
            infos.append(timed(["info", str(path)]))
        size, file_size = page.stat().st_size, path.stat().st_size

        from robocon.formats.reader import read_match
        from robocon.formats.units import NS
        from robocon.viewer.export import export_html
        from robocon.viewer.model import MatchView

        log = read_match(path)
        view = MatchView(log)
        start = time.perf_counter()
        export_html(log, path.name)
        build = time.perf_counter() - start
    export, info = statistics.median(exports), statistics.median(infos)
    print(f"file                     {path.name}: {view.end_ns / NS:g} s, {view.n_frames} frames, "
          f"{len(view.bodies)} bodies, {file_size / 1e6:.2f} MB")
    print(f"page                     {size / 1e6:.2f} MB                  target < 10 MB")
    print(f"robocon export (median)  {export:.3f} s                 target < 5 s")
    print(f"robocon info (median)    {info:.3f} s")
    print(f"export / info            {export / info:.2f}x")
    print(f"export_html alone        {build:.3f} s (file already read)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
