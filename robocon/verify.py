"""robocon verify: re-simulate a match from its own file and compare, record by record (SPEC 6-8).

The file carries everything a match needs (the resolved config, the seed and the source of every
program and helper module), so `verify` lays those sources out in a temporary folder, runs the
match again from there and compares the new file with the recorded one. Identical bytes is the
fast path; otherwise every record is compared (robocon.formats.diff), and the verdict names the
first divergent simulated second and what differs (which body and where, which robot's output...).

The re-simulation runs the file's programs exactly as `robocon record` runs a match: in the
supervised simulation process (robocon.supervisor: the backstop, the memory cap, contained
faults, the fixed hash seed), never in this process, and its file is written by the recording
process from what the simulation streamed. The comparison runs here, on those bytes, in code the
programs cannot reach. The simulation process is confined (engine.confine) before it loads the
programs, where the platform allows: it may write only the folder the sources are laid out in,
read only that and the Python installation, and open no socket (network or local); the re-simulated
file's folder and the recorded file are outside its reach. Whether to run a file's programs at
all is the command line's question (robocon.consent).

A file that ended early (interrupted, aborted, truncated by a crash) is re-simulated only as far
as it was recorded and compared over that span.
"""

from __future__ import annotations

import io
import posixpath
import sys
import tempfile
import tokenize
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, NamedTuple

import robocon
from robocon.engine.config import ConfigError, from_dict
from robocon.formats import schema as S
from robocon.formats.diff import Difference, compare, second_of, seconds_text
from robocon.formats.reader import MatchFileError, MatchLog, read_match_bytes
from robocon.formats.records import Status
from robocon.formats.units import STEP_NS, STEPS_PER_SECOND

MAX_UP = 32            # "../" levels a source path may climb above the match's folder
MAX_LISTED = 20        # differences listed in a verdict; the rest are counted


@dataclass
class Verdict:
    """The outcome of `verify`: whether the re-simulation reproduced the file, and if not where
    and how it first differs."""

    identical: bool
    message: str                # one or a few lines for the user
    first_second: int | None    # first divergent simulated second: a difference at t lies in second ceil(t)
    differences: list[str]      # what differs, earliest first (a body, a robot's output, the result...)
    version_mismatch: bool


class _Span(NamedTuple):
    """How far to re-simulate and compare: all of it (steps None), or the first `steps` steps."""

    steps: int | None
    ended: str | None           # how the recording ended early, for the message


# --------------------------------------------------------------------------------------------------
# Public API


def verify(path, *, wall_limit: float = 10.0, memory_limit: int | None = 2 * 1024**3,
           on_note: Callable[[str], object] | None = None) -> Verdict:
    """Re-simulate the match file at `path` from its own inputs alone and compare the result.

    Raises MatchFileError (one line) if the file is not a readable match file, KeyboardInterrupt
    if a Ctrl-C (or hang-up, or SIGTERM) ended the re-simulation. wall_limit and memory_limit
    (bytes the robots may allocate, an equal share each; None: no cap): as for `robocon record`.
    on_note(line) is called with each note on what is compared (another robocon version, another
    runtime, a file that ends early) as soon as it is known, before the re-simulation; the notes
    also head the verdict's message.
    """
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise MatchFileError(name, f"cannot read: {exc.strerror or exc}") from None
    log = read_match_bytes(data, name, essentials_only=True)
    recorded_version = str(log.inputs.get("version", "unknown"))
    mismatch = recorded_version != robocon.__version__
    head = []

    def note(line: str) -> None:
        head.append(line)
        if on_note is not None:
            on_note(line)

    if mismatch:
        note(f"{name}: recorded with robocon {recorded_version}, this is robocon "
             f"{robocon.__version__}: the re-simulation may differ")
    runtime_differs = _runtime_note(name, log.inputs.get("runtime"))
    if runtime_differs:
        note(runtime_differs)
    config = log.inputs.get("config")
    if not isinstance(config, dict):
        raise MatchFileError(name, f"its {S.INPUTS} record holds no match config")
    span = _span(log)
    if span.ended:
        note(f"{name}: the file ends early ({span.ended}); re-simulated and compared up to "
             f"{seconds_text(span.steps * STEP_NS)}")

    with tempfile.TemporaryDirectory(prefix="robocon-verify-") as tmp, \
            tempfile.TemporaryDirectory(prefix="robocon-verify-out-") as out_folder:
        base = _lay_out_sources(log, config, Path(tmp), name)
        for program in _programs(config):
            if posixpath.normpath(program) not in log.sources:
                note(f"{name}: the file holds no source for {program}, so the re-simulation cannot run it")
        try:
            match = from_dict(config, base)
        except ConfigError as exc:
            if not mismatch:
                raise MatchFileError(name, f"its embedded match config is invalid: {exc}") from None
            return _cannot(name, head, f"its match config does not load in this version: {exc}")
        from robocon.supervisor import RecordingFailed, record

        signals = []
        try:
            outcome = record(match, Path(out_folder) / "verify.mcap", wall_limit=wall_limit,
                             memory_limit=memory_limit, stop_after=span.steps, recorded_files=log.files,
                             confine=tmp,
                             on_signal=signals.append, on_warning=lambda text: head.append(f"{name}: re-simulating: {text}"))
        except RecordingFailed as exc:
            return _cannot(name, head, f"the re-simulation failed: {exc}")
        if signals:
            raise KeyboardInterrupt
        again = outcome.path.read_bytes()

    if again == data:
        return _verdict(name, head, [], span, mismatch, sim_abort=None)
    log = read_match_bytes(data, name)
    sim = read_match_bytes(again, "re-simulation")
    diffs = compare(log, sim, span.steps, ignore_version=mismatch, ignore_runtime=bool(runtime_differs))
    sim_abort = outcome.result.abort if outcome.result.status == Status.ABORTED else None
    return _verdict(name, head, diffs, span, mismatch, sim_abort, runtime_differs=bool(runtime_differs))


def _runtime_note(name: str, recorded: Any) -> str | None:
    """A line saying how the runtime the file was recorded under differs from this one (the
    versions that decide the numbers, engine.match.runtime_versions), or None if it does not."""
    from robocon.engine.match import runtime_versions

    here = runtime_versions()
    if not isinstance(recorded, dict):
        recorded = {}
    differ = [key for key in here if str(recorded.get(key, "unknown")) != here[key]]
    if not differ:
        return None
    then = ", ".join(f"{_RUNTIME_NAMES[key]} {recorded.get(key, 'unknown')}" for key in differ)
    now = ", ".join(f"{_RUNTIME_NAMES[key]} {here[key]}" for key in differ)
    return (f"{name}: recorded under {then}; this is {now}: the numbers may differ in the last digits, "
            "and the re-simulation with them")


_RUNTIME_NAMES = {"python": "Python", "pymunk": "pymunk", "numpy": "numpy", "fissix": "fissix"}


# --------------------------------------------------------------------------------------------------
# Re-simulation set-up


def _span(log: MatchLog) -> _Span:
    """How much of the match the file holds: all of it, or how many physics steps."""
    result = log.result
    status = result.status if result is not None else None
    if status == Status.COMPLETE:
        return _Span(None, None)
    if status in (Status.INTERRUPTED, Status.ABORTED) and result.recorded_until < 1e7:
        steps = round(result.recorded_until * STEPS_PER_SECOND)
        if status == Status.INTERRUPTED:
            return _Span(steps, f"interrupted at {seconds_text(steps * STEP_NS)}")
        # The step during which the recording was aborted did not complete; stop before it (a
        # turn stuck in one call would hang the re-simulation too).
        why = f": {result.abort.message}" if result.abort is not None and result.abort.message else ""
        return _Span(max(steps - 1, 0), f"aborted at {seconds_text(steps * STEP_NS)}{why}")
    second = log.hashes[-1][1] if log.hashes else 0
    if not (isinstance(second, int) and 0 <= second < 1e7):
        raise MatchFileError(log.path, f"its last state hash names second {second!r}")
    return _Span(second * STEPS_PER_SECOND, f"truncated after {second} s")


def _ups(rel: Any, name: str, what: str) -> int:
    """How many folders a relative path from the match's folder climbs ("../"); refuses
    absolute paths and paths that are not a file's."""
    if not isinstance(rel, str) or not rel or "\0" in rel:
        raise MatchFileError(name, f"{what} {rel!r} is not a file path")
    norm = posixpath.normpath(rel.replace("\\", "/") if _windows() else rel)
    parts = norm.split("/")
    if norm.startswith("/") or (len(parts[0]) == 2 and parts[0][1] == ":"):
        raise MatchFileError(name, f"{what} {rel!r} is an absolute path")
    up = next((i for i, p in enumerate(parts) if p != ".."), len(parts))
    if up == len(parts) or norm == ".":
        raise MatchFileError(name, f"{what} {rel!r} is not a file path")
    if up > MAX_UP:
        raise MatchFileError(name, f"{what} {rel!r} climbs more than {MAX_UP} folders")
    return up


def _windows() -> bool:
    return sys.platform == "win32"


def programs_of(path) -> list[str]:
    """The program paths a match file's inputs name (what verify would run); MatchFileError if
    it is not a readable match file."""
    try:
        with open(path, "rb") as f:
            log = read_match_bytes(f, str(path), essentials_only=True)
    except OSError as exc:
        raise MatchFileError(str(path), f"cannot read: {exc.strerror or exc}") from None
    config = log.inputs.get("config")
    return [str(p) for p in _programs(config)] if isinstance(config, dict) else []


def _programs(config: dict) -> list:
    """The program paths the config's robot rows name (validated later, by from_dict)."""
    rows = config.get("robots")
    if not isinstance(rows, list):
        return []
    return [r["program"] for r in rows if isinstance(r, dict) and "program" in r]


def _lay_out_sources(log: MatchLog, config: dict, tmp: Path, name: str) -> Path:
    """Write every embedded source into a fresh tree under `tmp`; return the match's base folder
    inside it, nested deep enough that paths starting with "../" stay in the tree."""
    programs = _programs(config)
    up = 0
    for program in programs:
        up = max(up, _ups(program, name, "program path"))
    for rel in log.sources:
        up = max(up, _ups(rel, name, "source path"))
    base = tmp.joinpath("src", *[f"up{i}" for i in range(up, 0, -1)])
    try:
        base.mkdir(parents=True)
        for rel, text in sorted(log.sources.items()):
            target = base.joinpath(*posixpath.normpath(rel).split("/"))
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(_source_bytes(text))
        for program in programs:  # a path such as "sub/../robot.py" needs its folders
            (base / program).parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MatchFileError(name, f"its sources cannot be laid out: {exc.strerror or exc}") from None
    return base


def _source_bytes(text: str) -> bytes:
    """The bytes a program had on disk, as far as it matters: its text in the encoding its coding
    declaration names (PEP 263), so that it decodes to the same text again."""
    raw = text.encode("utf-8", "surrogatepass")
    try:
        encoding, _ = tokenize.detect_encoding(io.BytesIO(raw).readline)
    except SyntaxError:
        return raw
    if encoding in ("utf-8", "utf-8-sig"):
        return raw
    try:
        return text.encode(encoding)
    except (LookupError, UnicodeError):
        return raw


# --------------------------------------------------------------------------------------------------
# Verdicts


def _verdict(name: str, head: list[str], diffs: list[Difference], span: _Span, mismatch: bool, sim_abort,
             runtime_differs: bool = False) -> Verdict:
    lines = list(head)
    over = "every record matches" if span.steps is None else "every record in that span matches"
    if not diffs:
        apart = {(True, False): " apart from the version", (False, True): " apart from the runtime's versions",
                 (True, True): " apart from the version and the runtime's"}.get((mismatch, runtime_differs), "")
        lines.append(f"{name}: identical: re-simulated from the file's own inputs alone, {over}{apart}")
        return Verdict(True, "\n".join(lines), None, [], mismatch)
    timed = [d for d in diffs if d.t_ns is not None]
    first_second = min(second_of(d.t_ns) for d in timed) if timed else None
    first = next((d for d in timed if second_of(d.t_ns) == first_second), diffs[0])
    untimed = [d for d in diffs if d.t_ns is None]
    if first_second is None:
        where = "the re-simulation differs"
    elif first_second == 0:
        where = "the re-simulation differs from the start (0 s)"
    else:
        where = (f"the re-simulation first diverges in second {first_second} "
                 f"({first_second - 1}-{first_second} s)")
    lines.append(f"{name}: DIFFERENT: {where}: {(untimed[0] if untimed else first).text}")
    if sim_abort:
        lines.append(f"the re-simulation was aborted: {sim_abort.message}")
    texts = [d.text if d.t_ns is None else f"{seconds_text(d.t_ns)}: {d.text}" for d in diffs]
    if len(texts) > MAX_LISTED:
        texts = texts[:MAX_LISTED] + [f"... and {len(texts) - MAX_LISTED} more differences"]
    return Verdict(False, "\n".join(lines), first_second, texts, mismatch)


def _cannot(name: str, head: list[str], why: str) -> Verdict:
    return Verdict(False, "\n".join([*head, f"{name}: DIFFERENT: cannot re-simulate: {why}"]), None, [why], True)
