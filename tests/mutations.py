"""The mutation check of issue 17: bugs a developer could really make, each of which the tests
must catch. Re-run it after changing the tests or the code they guard:

    python tests/mutations.py              # every mutation
    python tests/mutations.py seed hash    # some of them, by name
    python tests/mutations.py --list

For each mutation the source tree is copied to a temporary folder, laid out as it installs
(robocon/, robocon/engine/, ... from pyproject's package-dir), one edit is made in the copy and
the test files named for it are run against the copy (PYTHONPATH puts it first). The mutation is
caught when they fail; the checkout itself is never touched. First the same tests run unmutated
and must pass, or nothing can be judged. When code moves, an edit's text is no longer found:
that is reported, and the text below needs updating. Exit status 0 when every mutation was
caught, 1 when one survived or could not be applied, 2 when the check itself could not run.

pytest does not collect this file (its name does not start with test_).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parents[1]


class Mutation(NamedTuple):
    name: str
    what: str
    path: str        # in the repository
    old: str         # must occur exactly once
    new: str
    tests: tuple     # test files (or node ids) that must fail


MUTATIONS = [
    Mutation("charge", "scheduler charge() pauses on clock > deadline instead of >=",
             "engine/scheduler.py",
             "        self.clock += ns\n        if self.clock >= self.deadline:",
             "        self.clock += ns\n        if self.clock > self.deadline:",
             ("tests/test_scheduler.py",)),
    Mutation("tick", "the loop tick pauses on clock > deadline instead of >=",
             "engine/sandbox.py",
             "        ctx.clock += loop\n        if ctx.clock >= ctx.deadline:",
             "        ctx.clock += loop\n        if ctx.clock > ctx.deadline:",
             ("tests/test_scheduler.py",)),
    Mutation("run_until", "scheduler run_until() skips a robot on clock > horizon instead of >=",
             "engine/scheduler.py",
             "if ctx.done or ctx.clock >= horizon:", "if ctx.done or ctx.clock > horizon:",
             ("tests/test_scheduler.py",)),
    Mutation("seed", "the seed dropped from the result record",
             "engine/match.py",
             "        seed=match.seed,\n", "",
             ("tests/test_match.py",)),
    Mutation("hash", "the state hash without the velocities",
             "engine/match.py",
             "    h.update(np.ascontiguousarray(world.velocities()).tobytes())\n", "",
             ("tests/test_match.py",)),
    Mutation("left_zone", "the left-zone point checked only every 16 steps",
             "engine/match.py",
             "if len(left_zone) < n_robots:", "if len(left_zone) < n_robots and step % 16 == 0:",
             ("tests/test_match.py", "tests/test_scoring.py")),
    Mutation("zone_edge", "zone 1's wall allowance put on its inner edge (tokens scored early)",
             "engine/arena.py",
             "    return (-beyond_wall, -along, arena.zone_depth, along)",
             "    return (0.0, -along, arena.zone_depth + beyond_wall, along)",
             ("tests/test_match.py",)),
    Mutation("heading", "writer pose change detection ignores the heading",
             "formats/writer.py",
             "        changed = (block != before).any(axis=2)",
             "        changed = (block[..., :2] != before[..., :2]).any(axis=2)",
             ("tests/test_formats.py",)),
    Mutation("tf_heading", "writer /tf change detection ignores the heading",
             "formats/writer.py",
             "        moved = (block != np.concatenate([self._tf_last[None], block[:-1]])).any(axis=2)",
             "        moved = (block != np.concatenate([self._tf_last[None], block[:-1]]))[..., :2].any(axis=2)",
             ("tests/test_formats.py",)),
    Mutation("body_index", "reader body-index bounds check off by one",
             "formats/reader.py",
             'ok = recs["i"] < n_bodies', 'ok = recs["i"] <= n_bodies',
             ("tests/test_formats.py",)),
    Mutation("mirrored_face", "a token's +y face with its vertices mirrored (the near miss)",
             "engine/vision.py",
             "((0, s / 2, s / 2), (0, 1, 0), (-1, 0, 0), (0, 0, 1)),",
             "((0, s / 2, s / 2), (0, 1, 0), (1, 0, 0), (0, 0, 1)),",
             ("tests/test_vision.py",)),
    Mutation("turned_face", "a token's +x face with its vertices starting at another corner",
             "engine/vision.py",
             "((s / 2, 0, s / 2), (1, 0, 0), (0, 1, 0), (0, 0, 1)),",
             "((s / 2, 0, s / 2), (1, 0, 0), (0, 0, -1), (0, 1, 0)),",
             ("tests/test_vision.py",)),
]


def package_dirs() -> dict[str, str]:
    """Repository folder -> installed package path, e.g. "engine" -> "robocon/engine"."""
    with open(ROOT / "pyproject.toml", "rb") as f:
        mapping = tomllib.load(f)["tool"]["setuptools"]["package-dir"]
    return {folder: package.replace(".", "/") for package, folder in mapping.items()}


def copy_tree(dest: Path) -> Path:
    """Copy the packages (as installed) and the tests to `dest`; return the packages' root."""
    site = dest / "site"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for folder, package in sorted(package_dirs().items(), key=lambda item: item[1]):
        shutil.copytree(ROOT / folder, site / package, ignore=ignore, dirs_exist_ok=True)
    shutil.copytree(ROOT / "tests", dest / "tests", ignore=ignore)
    shutil.copy(ROOT / "pyproject.toml", dest / "pyproject.toml")
    return site


def run_tests(copy: Path, env: dict, tests) -> tuple[int, str]:
    """pytest on `tests` in the copy: (exit status, the first failing test or the last line)."""
    done = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                           "-o", "addopts=", "-rf", *tests],
                          cwd=copy, env=env, capture_output=True, text=True)
    failed = re.findall(r"^FAILED (\S+)", done.stdout, re.M)
    lines = done.stdout.strip().splitlines() or done.stderr.strip().splitlines() or [""]
    return done.returncode, failed[0] if failed else lines[-1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help="mutations to run (default: all)")
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    args = parser.parse_args()
    if args.list:
        for m in MUTATIONS:
            print(f"{m.name:14} {m.path:22} {m.what}")
        return 0
    unknown = set(args.names) - {m.name for m in MUTATIONS}
    if unknown:
        print(f"unknown mutation {', '.join(sorted(unknown))}; see --list", file=sys.stderr)
        return 2
    chosen = [m for m in MUTATIONS if not args.names or m.name in args.names]
    where = package_dirs()

    with tempfile.TemporaryDirectory(prefix="robocon-mutants-") as tmp:
        copy = Path(tmp)
        site = copy_tree(copy)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]),
               "PYTHONDONTWRITEBYTECODE": "1"}
        probe = subprocess.run([sys.executable, "-c", "import robocon.engine; print(robocon.engine.__file__)"],
                               cwd=copy, env=env, capture_output=True, text=True)
        if not probe.stdout.startswith(str(site)):
            print(f"the copy is not what gets imported: {probe.stdout.strip() or probe.stderr.strip()}",
                  file=sys.stderr)
            return 2
        all_tests = sorted({t for m in chosen for t in m.tests})
        status, last = run_tests(copy, env, all_tests)
        if status != 0:
            print(f"the tests fail without any mutation ({last}); fix that first", file=sys.stderr)
            return 2

        survived = 0
        for m in chosen:
            folder, _, rest = m.path.partition("/")
            target = site / where[folder] / rest
            original = target.read_text()
            count = original.count(m.old)
            if count != 1:
                print(f"NOT APPLIED  {m.name}: its text occurs {count} times in {m.path} (update it here)")
                survived += 1
                continue
            target.write_text(original.replace(m.old, m.new))
            try:
                status, first = run_tests(copy, env, m.tests)
            finally:
                target.write_text(original)
            if status == 1:
                print(f"caught       {m.name}: {first}")
            else:
                survived += 1
                print(f"SURVIVED     {m.name} ({m.what}): {first}")
    print(f"{len(chosen) - survived} of {len(chosen)} mutations caught")
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
