"""robocon batch, what to run: many matches over seeds and zone line-ups, planned before any runs.

A batch is a list of `Planned` matches, each a MatchConfig exactly as `robocon record` would
build it for the same inputs (so each match file is byte-identical to that recording) and the
name of its file in the output folder. `plan()` builds the list from one or more base matches
(programs on the command line, a match file, or a folder of match files), the seeds and the
rotation; everything wrong with the inputs (a missing program, a bad seed range) is found here,
before any match runs.

Where the matches run is robocon.workers (local processes) or robocon.cluster (Dask); what comes
out is robocon.results.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import re
import tomllib
from pathlib import Path
from typing import NamedTuple

import robocon
from robocon.engine.config import MatchConfig, load_match, match_from_programs, to_dict, with_overrides
from robocon.formats.errors import RoboconError
from robocon.formats.records import Status
from robocon.formats.units import TEAMS

ROTATIONS = ("none", "rotations", "all")
MAX_MATCHES = 1_000_000


class BatchInputError(RoboconError):
    """Bad batch input (a seed range, a rotation, a batch file): one line, exit status 2."""

    exit_status = 2


class Planned(NamedTuple):
    """One match of a batch: its file's name in the output folder and its resolved config."""

    name: str
    match: MatchConfig


@dataclasses.dataclass(frozen=True)
class BatchSpec:
    """A batch as given: base matches (already loaded and checked), seeds (None: each match
    file's own), the rotation ("none", "rotations": the 4 turns of the line-up round the arena,
    "all": every assignment of the robots to zones), an optional duration, and untrusted (as
    `record --untrusted`)."""

    matches: tuple[MatchConfig, ...]
    seeds: tuple[int, ...] | None = None
    rotate: str = "none"
    duration: float | None = None
    untrusted: bool = False


def parse_seeds(text: str, where: str = "--seeds") -> tuple[int, ...]:
    """Seeds from "0-99", "3,5,8" or "0-9,20-29" (ranges inclusive), in the order given."""
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)(?:\s*-\s*(\d+))?", part)
        if not m:
            raise BatchInputError(f"{where}: {part!r} is not a seed or a range; allowed: e.g. 0-99, 3,5,8 "
                                  "or 0-9,20-29 (whole numbers, ranges inclusive)")
        first = int(m.group(1))
        last = int(m.group(2)) if m.group(2) is not None else first
        if last < first:
            raise BatchInputError(f"{where}: the range {part} runs backwards; allowed: FIRST-LAST with "
                                  "FIRST <= LAST")
        if last - first + len(seeds) >= MAX_MATCHES:
            raise BatchInputError(f"{where}: {text} is over {MAX_MATCHES} seeds")
        seeds.extend(range(first, last + 1))
    seen: set[int] = set()
    for seed in seeds:
        if seed in seen:
            raise BatchInputError(f"{where}: seed {seed} is given twice")
        seen.add(seed)
    return tuple(seeds)


def seeds_from_toml(value, where: str) -> tuple[int, ...]:
    if isinstance(value, str):
        return parse_seeds(value, where)
    if isinstance(value, int) and not isinstance(value, bool):
        return parse_seeds(str(value), where)
    if isinstance(value, list) and all(isinstance(v, int) and not isinstance(v, bool) for v in value):
        return parse_seeds(",".join(str(v) for v in value), where)
    raise BatchInputError(f"{where}: {value!r} is not seeds; allowed: a range text such as \"0-99\" or a list "
                          "of whole numbers")


def load_bases(programs, match_path, base_dir: Path) -> tuple[MatchConfig, ...]:
    """The base matches: the programs (zones 0, 1, ... as `robocon record` gives them), or a match
    file, or every *.toml match file in a folder (in name order)."""
    if programs and match_path:
        raise BatchInputError("give robot programs or --match, not both")
    if programs:
        return (match_from_programs(list(programs), base_dir),)
    if match_path is None:
        raise BatchInputError("no matches to run: give robot programs, --match FILE or FOLDER, or a batch file")
    path = Path(match_path)
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix == ".toml" and p.is_file())
        if not files:
            raise BatchInputError(f"{match_path}: holds no match files (*.toml)")
        return tuple(load_match(p) for p in files)
    return (load_match(match_path),)


def load_batch_file(path: str | Path) -> dict:
    """A batch file (TOML): programs = [...] or match = "FILE or FOLDER" (relative to the batch
    file), seeds = "0-99", rotate = "none" | "rotations" | "all", duration, output, jobs,
    scheduler, wall_limit, memory_limit (MB), untrusted. Returns those keys, paths made absolute."""
    name = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise BatchInputError(f"{name}: cannot read the batch file: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise BatchInputError(f"{name}: not valid TOML: {exc}") from None
    known = {"programs", "match", "seeds", "rotate", "duration", "output", "jobs", "scheduler",
             "wall_limit", "memory_limit", "untrusted"}
    for key in data:
        if key not in known:
            raise BatchInputError(f"{name}: unknown key {key!r}; allowed: {', '.join(sorted(known))}")
    folder = Path(path).absolute().parent
    out = dict(data)
    if "programs" in out:
        if not (isinstance(out["programs"], list) and all(isinstance(p, str) for p in out["programs"])):
            raise BatchInputError(f"{name}: programs: allowed: a list of paths to robot programs")
        out["programs"] = [str(folder / p) for p in out["programs"]]
    for key in ("match", "output"):
        if key in out:
            if not isinstance(out[key], str):
                raise BatchInputError(f"{name}: {key}: allowed: a path")
            out[key] = str(folder / out[key])
    if "seeds" in out:
        out["seeds"] = seeds_from_toml(out["seeds"], f"{name}: seeds")
    if "rotate" in out:
        rotate = out["rotate"]
        if rotate is True:
            rotate = "rotations"
        elif rotate is False:
            rotate = "none"
        if rotate not in ROTATIONS:
            raise BatchInputError(f"{name}: rotate: {rotate!r}; allowed: {', '.join(ROTATIONS)}")
        out["rotate"] = rotate
    for key, kind in (("duration", (int, float)), ("jobs", int), ("scheduler", str), ("wall_limit", (int, float)),
                      ("memory_limit", int), ("untrusted", bool)):
        if key in out and (not isinstance(out[key], kind) or (kind is not bool and isinstance(out[key], bool))):
            raise BatchInputError(f"{name}: {key}: {out[key]!r} is not allowed here")
    return out


def lineups(match: MatchConfig, rotate: str) -> list[MatchConfig]:
    """The match with its robots moved round the zones: as given, its 4 rotations, or every
    assignment of its robots to distinct zones (a robot's start pose is in its zone's frame)."""
    if rotate == "none":
        return [match]
    zones = [r.zone for r in match.robots]
    if rotate == "rotations":
        assignments = [[(z + turn) % len(TEAMS) for z in zones] for turn in range(len(TEAMS))]
    else:
        assignments = [list(p) for p in itertools.permutations(TEAMS, len(zones))]
    out = []
    for assignment in assignments:
        robots = tuple(sorted((dataclasses.replace(r, zone=z) for r, z in zip(match.robots, assignment)),
                              key=lambda r: r.zone))
        out.append(dataclasses.replace(match, robots=robots))
    return out


def _stem(program: str) -> str:
    stem = program[:-3] if program.endswith(".py") else program
    return re.sub(r"[^A-Za-z0-9._-]+", "~", stem.strip("./").replace("/", "~")) or "program"


def match_name(match: MatchConfig, width: int) -> str:
    """The file name for a match: its seed and who is in which zone, e.g. s007_z0-mine_z1-rival.mcap."""
    who = "_".join(f"z{r.zone}-{_stem(r.program)}" for r in match.robots)
    return f"s{match.seed:0{width}d}_{who}.mcap"


def plan(spec: BatchSpec) -> list[Planned]:
    """Every match of the batch, named, in a fixed order (base match, seed, line-up); a line-up
    that repeats another exactly (four copies of one program rotated) is run once."""
    seeds_width = len(str(max(spec.seeds))) if spec.seeds else 3
    planned: list[Planned] = []
    by_name: dict[str, str] = {}
    seen: set[str] = set()
    for base in spec.matches:
        seeds = spec.seeds if spec.seeds is not None else (base.seed,)
        for seed in seeds:
            with_seed = with_overrides(base, seed=seed, duration=spec.duration, untrusted=spec.untrusted)
            for match in lineups(with_seed, spec.rotate):
                key = inputs_key(match)
                if key in seen:
                    continue
                seen.add(key)
                name = match_name(match, max(seeds_width, 3))
                if name in by_name:
                    stem, n = name[:-len(".mcap")], 2
                    while f"{stem}_{n}.mcap" in by_name:
                        n += 1
                    name = f"{stem}_{n}.mcap"
                by_name[name] = key
                planned.append(Planned(name, match))
    if len(planned) > MAX_MATCHES:
        raise BatchInputError(f"the batch is {len(planned)} matches, over {MAX_MATCHES}")
    return planned


def inputs_key(match: MatchConfig) -> str:
    """The match's inputs as text (its config as the file records it, and where its programs
    are), so two planned matches that are the same match compare equal."""
    return json.dumps([to_dict(match), str(match.base_dir), robocon.__version__], sort_keys=True)


# -- running it ----------------------------------------------------------------------------------------

class Ran(NamedTuple):
    """What a batch run left: a row per finished match (in plan order), how many matches were
    kept from an earlier run (--resume), and whether a Ctrl-C cut it short."""

    rows: list[dict]
    kept: int
    interrupted: bool


def run_batch(planned: list[Planned], output: Path, *, jobs: int = 1, pool=None, wall_limit: float = 10.0,
              memory_limit: int | None = 2 * 1024**3, resume: bool = False, on_done=None,
              on_running=None, on_signal=None, on_file=None) -> Ran:
    """Run the planned matches into the folder `output`, writing results.csv and results.json
    there (also when interrupted: for the matches finished). pool: a robocon.cluster.DaskPool,
    or None for `jobs` local recording processes. on_done(row, done, kept): after each match (done: of all, kept: of those from before)
    (row["status"] "failed" if it recorded nothing); on_running(fraction): the matches in progress
    on local workers, as the sum of the fraction of each done. Matches interrupted by Ctrl-C get no row;
    their files (marked interrupted) are recorded again by --resume. on_file(path): each finished
    match file and then the table, once written (a RemoteFolder's put)."""
    from robocon.results import CSV_NAME, JSON_NAME, failed_row, resumable, row_from_file, row_from_result, write_table
    from robocon.supervisor import _Signals
    from robocon.workers import job_for, run_local

    output.mkdir(parents=True, exist_ok=True)
    rows: dict[str, dict] = {}
    todo: list[Planned] = []
    for p in planned:
        row = resumable(output / p.name, p.match) if resume else None
        if row is not None:
            rows[p.name] = row
        else:
            todo.append(p)
    kept = len(rows)
    by_name = {p.name: p for p in todo}
    done = [kept]

    def on_outcome(outcome) -> None:
        p = by_name[outcome.name]
        if outcome.path is None:
            row = failed_row(p.name, p.match, outcome.error)
        elif outcome.result is not None and outcome.result.status == Status.INTERRUPTED:
            return
        elif outcome.result is not None and outcome.result.status == Status.COMPLETE:
            row = row_from_result(p.name, outcome.path.read_bytes(), outcome.result, p.match.seed, p.match.duration)
        else:
            row = row_from_file(p.name, outcome.path.read_bytes())
        rows[p.name] = row
        if on_file is not None and outcome.path is not None:
            on_file(outcome.path)
        done[0] += 1
        if on_done is not None:
            on_done(row, done[0], kept)

    with _Signals(on_signal) as signals:
        if todo:
            if pool is None:
                run_local([(p.name, job_for(p.match, output / p.name, wall_limit, memory_limit)) for p in todo],
                          jobs, on_outcome, signals, on_running)
            else:
                pool.run(todo, output, wall_limit, memory_limit, on_outcome, signals)
        interrupted = signals.count > 0
    ordered = [rows[p.name] for p in planned if p.name in rows]
    write_table(output, ordered)
    if on_file is not None:
        for name in (CSV_NAME, JSON_NAME):
            on_file(output / name)
    return Ran(ordered, kept, interrupted)


class RemoteFolder:
    """An output folder given as an fsspec URL (s3://bucket/runs/night, gcs://..., file://...):
    the batch runs into a local staging folder and each finished file, then the table, is put
    there as soon as it is written. --resume first fetches the planned files already there."""

    def __init__(self, url: str):
        try:
            import fsspec
        except ImportError:
            raise BatchInputError(f"{url}: an output URL needs fsspec: pip install 'robocon[cluster]'") from None
        try:
            self.fs, self.root = fsspec.core.url_to_fs(url)
            self.fs.makedirs(self.root, exist_ok=True)
        except (ValueError, ImportError, OSError) as exc:
            raise BatchInputError(f"{url}: cannot write the batch there: {exc}") from None
        self.url = url

    def _path(self, name: str) -> str:
        return f"{self.root.rstrip('/')}/{name}"

    def holding(self, names: list[str]) -> list[str]:
        """Which of `names` are already there."""
        return [n for n in names if self.fs.exists(self._path(n))]

    def fetch(self, names: list[str], staging: Path) -> None:
        for name in self.holding(names):
            self.fs.get_file(self._path(name), str(staging / name))

    def put(self, path: Path) -> None:
        self.fs.put_file(str(path), self._path(path.name))
