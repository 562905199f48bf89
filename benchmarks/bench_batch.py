"""Benchmark: `robocon batch` of demo matches, -j 1 against -j 2, against `robocon record` and the floor.

    python benchmarks/bench_batch.py [--matches 16] [--repeats 3] [--rounds 1] [--against REV]

In one run, side by side (these machines are shared: only the ratios mean anything):
- `robocon batch` of MATCHES demo matches (seeds 0..MATCHES-1, 180 s each) with -j 1 and -j 2,
  each the whole command: the speed-up of -j 2 (on a 2-core machine; target >= 1.8x), the
  issue's measure: one batch of all the matches at each -j;
- the per-match cost of the -j 1 batch against one `robocon record` of the demo as a whole
  process (start-up included; target within 10 %);
- both against the physics floor as a whole process: a fresh interpreter that builds the bare
  pymunk scene of the demo (standard arena, four robots driving) and steps it for 180 s at
  1/64 s, with no programs, no vision and no log (bench_record.physics_floor; target < 4x).
The -j 1 and -j 2 batches run REPEATS times, alternating (-j 1, -j 2, -j 1, ...), so that both
see the same machine load; each figure is the median over the repeats (the speed-up: of each
repeat's pair). Then each match runs as a `robocon record` beside a floor run; the records'
times are averaged (the same matches), the floor's is the median. --rounds splits the matches
into that many smaller batches (each paying its start-up; times summed over them), each round's
batches, records and floors run together.

--against REV also runs each round's batches and records with the code of git revision REV
(checked out into a temporary worktree, as bench_record --against does), beside this tree's, on
REV's own demo (its examples are its code too: a change to the demo programs changes the matches),
and prints this tree's per-match cost and floor ratios against REV's. REV's files are compared
with this tree's only when the two demos are the same programs.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

_FLOOR = f"""
import sys
sys.path.insert(0, {str(HERE)!r})
from bench_record import physics_floor
from robocon import examples
from robocon.engine.config import load_match
physics_floor(load_match(examples.path("demo.toml")))
"""


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed(args, cwd: Path) -> tuple[float, float]:
    """(wall seconds, CPU seconds) of the command, its processes' children included (each
    robocon process waits for those it starts, so their CPU time is counted)."""
    cpu, start = _children_cpu(), time.perf_counter()
    subprocess.run(args, cwd=cwd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start, _children_cpu() - cpu


def timed_with(shim: Path, args, cwd: Path) -> tuple[float, float]:
    """timed(), with the robocon that `shim` (bench_record._package_shim) puts first."""
    env = {**os.environ, "PYTHONPATH": str(shim)}
    cpu, start = _children_cpu(), time.perf_counter()
    subprocess.run([sys.executable, "-P", *args[1:]], cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - start, _children_cpu() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--matches", type=int, default=16)
    parser.add_argument("--repeats", type=int, default=3, help="times each batch runs; medians reported (default 3)")
    parser.add_argument("--rounds", type=int, default=1, help="rounds the matches are split into (default 1)")
    parser.add_argument("--against", metavar="REV", help="Also run the batches with the code of this git revision.")
    args = parser.parse_args()
    from robocon import examples

    demo = str(examples.path("demo.toml"))
    robocon = [sys.executable, "-m", "robocon"]
    per_round = -(-args.matches // args.rounds)
    records, floors = [], []
    # jobs -> [wall, CPU] of each repeat, summed over the rounds; and the same of REV's, with its records
    batches = {jobs: [[0.0, 0.0] for _ in range(args.repeats)] for jobs in (1, 2)}
    against = {**{jobs: [[0.0, 0.0] for _ in range(args.repeats)] for jobs in (1, 2)}, "records": []}
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp:
        tmp = Path(tmp)
        shim = _against(args.against, tmp) if args.against else None
        rev_demo = str(tmp / "against" / Path(demo).resolve().relative_to(HERE.parent.resolve())) if shim else None
        same_demo = shim is not None and _same_demo(Path(demo).parent, Path(rev_demo).parent)
        try:
            _rounds(args, (demo, rev_demo), robocon, per_round, tmp, shim, records, floors, batches, against)
        finally:
            if shim is not None:
                subprocess.run(["git", "-C", str(HERE.parent), "worktree", "remove", "--force", str(tmp / "against")],
                               check=True)
        same = all((tmp / p.parent.name.replace("j2", "j1") / p.name).read_bytes() == p.read_bytes()
                   for p in tmp.glob("j2-*/*.mcap"))
        same = same and all(p.read_bytes() == (tmp / f"r{int(p.name[1:4])}.mcap").read_bytes()
                            for p in tmp.glob("j1-*/*.mcap"))
        if shim is not None and same_demo:
            same = same and all(p.read_bytes() == (tmp / p.parent.name[4:] / p.name).read_bytes()
                                for p in tmp.glob("rev-j*/*.mcap"))
    _report(args, same, records, floors, batches, against if shim is not None else None, same_demo)


def _same_demo(mine: Path, theirs: Path) -> bool:
    """True if the two example folders hold the same demo files (then the matches must be too)."""
    names = sorted(p.name for p in mine.iterdir() if p.suffix in (".py", ".toml"))
    return names == sorted(p.name for p in theirs.iterdir() if p.suffix in (".py", ".toml")) and all(
        (mine / n).read_bytes() == (theirs / n).read_bytes() for n in names)


def _against(rev: str, tmp: Path) -> Path:
    """REV checked out into tmp/against, and a folder that puts its robocon first on sys.path."""
    from bench_record import _package_shim

    tree = tmp / "against"
    subprocess.run(["git", "-C", str(HERE.parent), "worktree", "add", "--detach", "-q", str(tree), rev], check=True)
    shim = _package_shim(tree, tmp / "shim")
    found = subprocess.run([sys.executable, "-P", "-c", "import robocon.batch; print(robocon.batch.__file__)"],
                           env={**os.environ, "PYTHONPATH": str(shim)}, capture_output=True, text=True, check=True)
    assert found.stdout.startswith(str(shim)), f"REV's robocon is not the one imported: {found.stdout}"
    return shim


def _rounds(args, demos, robocon, per_round, tmp, shim, records, floors, batches, against) -> None:
    demo, rev_demo = demos
    for n in range(args.rounds):
        first, last = n * per_round, min(args.matches, (n + 1) * per_round) - 1
        if first > last:
            break
        for r in range(args.repeats):
            for jobs in (1, 2):
                batch = [*robocon, "batch", "--match", demo, "--seeds", f"{first}-{last}", "-j", str(jobs)]
                if shim is not None:
                    rev_batch = [*robocon, "batch", "--match", rev_demo, "--seeds", f"{first}-{last}", "-j",
                                 str(jobs)]
                    _add(against[jobs][r], timed_with(shim, [*rev_batch, "-o", f"rev-j{jobs}-{n}-{r}"], tmp))
                _add(batches[jobs][r], timed([*batch, "-o", f"j{jobs}-{n}-{r}"], tmp))
        for seed in range(first, last + 1):     # the same matches, one `robocon record` each
            records.append(timed([*robocon, "record", "--match", demo, "--seed", str(seed), "-q", "-o",
                                  f"r{seed}.mcap"], tmp))
            if shim is not None:
                against["records"].append(timed_with(shim, [*robocon, "record", "--match", rev_demo, "--seed",
                                                            str(seed), "-q", "-o", f"rev-r{seed}.mcap"], tmp))
            floors.append(timed([sys.executable, "-c", _FLOOR], tmp))


def _add(total: list, wall_cpu: tuple[float, float]) -> None:
    total[0] += wall_cpu[0]
    total[1] += wall_cpu[1]


def _per_match(args, repeats: list) -> tuple[float, float]:
    """(wall, CPU) seconds per match: the medians over the repeats."""
    return (statistics.median(w for w, _ in repeats) / args.matches,
            statistics.median(c for _, c in repeats) / args.matches)


def _speed_up(batches) -> float:
    """The median over the repeats of -j 1's wall time over -j 2's."""
    return statistics.median(one[0] / two[0] for one, two in zip(batches[1], batches[2]))


def _report(args, same, records, floors, batches, against, same_demo) -> None:
    record, floor = (statistics.fmean(w for w, _ in records), statistics.median(w for w, _ in floors))
    record_cpu, floor_cpu = (statistics.fmean(c for _, c in records), statistics.median(c for _, c in floors))
    (per1, cpu1), (per2, cpu2) = _per_match(args, batches[1]), _per_match(args, batches[2])
    rounds = f" in {args.rounds} rounds" if args.rounds > 1 else ""
    print(f"{args.matches} demo matches (180 s, 4 robots each){rounds}: batch -j 1 and -j 2, alternating, "
          f"{args.repeats} times (medians), then each match's record and a floor")
    print(f"files identical (-j 1, -j 2, record): {same}; load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores (the speed-up needs free cores; CPU seconds do not)")
    print(f"{'':24}{'wall s':>9}{'CPU s':>9}")
    print(f"{'batch -j 1, per match':24}{per1:9.3f}{cpu1:9.3f}")
    print(f"{'batch -j 2, per match':24}{per2:9.3f}{cpu2:9.3f}")
    print(f"{'robocon record':24}{record:9.3f}{record_cpu:9.3f}   (each of the matches alone, whole process, mean)")
    print(f"{'physics floor process':24}{floor:9.3f}{floor_cpu:9.3f}   (median)")
    print(f"speed-up -j 2 / -j 1     {_speed_up(batches):6.2f}x wall                  target >= 1.8x"
          f"   (each repeat: {', '.join(f'{one[0] / two[0]:.2f}' for one, two in zip(batches[1], batches[2]))})")
    print(f"per match -j 1 / record  {per1 / record:6.2f}x wall  {cpu1 / record_cpu:6.2f}x CPU      target <= 1.10x")
    print(f"record / floor           {record / floor:6.2f}x wall  {record_cpu / floor_cpu:6.2f}x CPU")
    print(f"per match -j 1 / floor   {per1 / floor:6.2f}x wall  {cpu1 / floor_cpu:6.2f}x CPU      target < 4x")
    if against is not None:
        print(f"{args.against}'s demo is {'the same as' if same_demo else 'not'} this tree's"
              f"{' (files compared too)' if same_demo else ': its matches differ, as they should'}")
        rev_wall = statistics.fmean(w for w, _ in against["records"])
        rev_cpu = statistics.fmean(c for _, c in against["records"])
        print(f"{args.against} robocon record {rev_wall:9.3f} wall s {rev_cpu:9.3f} CPU s   "
              f"(/ floor {rev_wall / floor:5.2f}x wall {rev_cpu / floor_cpu:5.2f}x CPU)")
        print(f"  this / {args.against}: {record / rev_wall:6.3f}x wall  {record_cpu / rev_cpu:6.3f}x CPU")
        for jobs in (1, 2):
            (wall, cpu), (mine_wall, mine_cpu) = _per_match(args, against[jobs]), _per_match(args, batches[jobs])
            print(f"{args.against} batch -j {jobs}, per match {wall:9.3f} wall s {cpu:9.3f} CPU s   "
                  f"(/ floor {wall / floor:5.2f}x wall {cpu / floor_cpu:5.2f}x CPU)")
            print(f"  this / {args.against}: {mine_wall / wall:6.3f}x wall  {mine_cpu / cpu:6.3f}x CPU")
        print(f"speed-up -j 2 / -j 1 of {args.against}: {_speed_up(against):6.2f}x wall"
              f"   (each repeat: {', '.join(f'{one[0] / two[0]:.2f}' for one, two in zip(against[1], against[2]))})")


if __name__ == "__main__":
    main()
