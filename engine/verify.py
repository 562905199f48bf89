"""robocon verify: re-simulate a match from its own file and compare, record by record (SPEC 6-8).

The file carries everything a match needs (the resolved config, the seed and the source of every
program and helper module), so `verify` lays those sources out in a temporary folder, runs the
match again there and compares the new file with the recorded one. Identical bytes is the fast
path; otherwise every record is compared, and the verdict names the first divergent simulated
second and what differs (which body and where, which robot's output, which score...).

A file that ended early (interrupted, aborted, truncated by a crash) is re-simulated only as far
as it was recorded and compared over that span. The re-simulation runs the embedded programs, as
`robocon record` does, and it needs the same fixed hash seed (PYTHONHASHSEED=0) to reproduce
programs whose output depends on hash order: the command line sets it.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import math
import posixpath
import sys
import tempfile
import tokenize
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

import robocon
from robocon.engine.config import ConfigError, from_dict
from robocon.engine.match import run_match
from robocon.formats import schema as S
from robocon.formats.reader import MatchFileError, MatchLog, read_match_bytes
from robocon.formats.records import Status
from robocon.formats.units import NS, STEP_NS, STEPS_PER_SECOND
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


class Difference(NamedTuple):
    """One difference between a recorded and a re-simulated match."""

    t_ns: int | None            # simulated time of the difference; None for the untimed inputs
    text: str


class _Span(NamedTuple):
    """How far to re-simulate and compare: all of it (steps None), or the first `steps` steps."""

    steps: int | None
    ended: str | None           # how the recording ended early, for the message


# --------------------------------------------------------------------------------------------------
# Public API


def verify(path, *, wall_limit: float = 10.0, memory_limit: int | None = None) -> Verdict:
    """Re-simulate the match file at `path` from its own inputs alone and compare the result.

    Raises MatchFileError (one line) if the file is not a readable match file. wall_limit: as for
    record (a turn longer than this many real seconds ends the re-simulation); memory_limit: bytes
    the re-simulation may allocate beyond what this process uses (None: no limit; POSIX only).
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
    if mismatch:
        head.append(f"{name}: recorded with robocon {recorded_version}, this is robocon "
                    f"{robocon.__version__}: the re-simulation may differ")
    config = log.inputs.get("config")
    if not isinstance(config, dict):
        raise MatchFileError(name, "its /robocon/inputs record holds no match config")
    span = _span(log)
    if span.ended:
        head.append(f"{name}: the file ends early ({span.ended}); re-simulated and compared up to "
                    f"{_secs(span.steps * STEP_NS)}")

    with tempfile.TemporaryDirectory(prefix="robocon-verify-") as tmp:
        base = _lay_out_sources(log, config, Path(tmp), name)
        for program in _programs(config):
            if posixpath.normpath(program) not in log.sources:
                head.append(f"{name}: the file holds no source for {program}, so the re-simulation "
                            "cannot run it")
        try:
            match = from_dict(config, base)
        except ConfigError as exc:
            if not mismatch:
                raise MatchFileError(name, f"its embedded match config is invalid: {exc}") from None
            return _cannot(name, head, f"its match config does not load in this version: {exc}")
        out = Path(tmp) / "out" / "verify.mcap"
        out.parent.mkdir()
        should_stop = None if span.steps is None else _stop_after(span.steps)
        try:
            with _memory_capped(memory_limit):
                outcome = run_match(match, out, should_stop=should_stop, wall_limit=wall_limit,
                                    recorded_files=log.files)
        except Exception as exc:
            if not mismatch:
                raise
            return _cannot(name, head, f"the re-simulation failed: {type(exc).__name__}: {exc}")
        again = outcome.path.read_bytes()

    if again == data:
        return _verdict(name, head, [], span, mismatch, sim_abort=None)
    log = read_match_bytes(data, name)
    sim = read_match_bytes(again, "re-simulation")
    diffs = compare(log, sim, span.steps, ignore_version=mismatch)
    sim_abort = outcome.result.abort if outcome.result.status == Status.ABORTED else None
    return _verdict(name, head, diffs, span, mismatch, sim_abort)


def compare(rec: MatchLog, sim: MatchLog, steps: int | None = None, *, ignore_version: bool = False) -> list[Difference]:
    """Every difference between a recorded and a re-simulated match, earliest first.

    steps: compare only the first `steps` physics steps (a file that ended early): poses, scores
    and hashes up to that time, robot output and events strictly before it (what the end of a
    recording flushes is not part of the match), and not the result.
    """
    cut = None if steps is None else steps * STEP_NS
    diffs: list[Difference] = []
    a_in, b_in = dict(rec.inputs), dict(sim.inputs)
    if ignore_version:
        a_in.pop("version", None)
        b_in.pop("version", None)
    _json_item(diffs, None, "inputs", a_in, b_in)
    _json_item(diffs, None, "scene", rec.scene.to_json(), sim.scene.to_json())
    _compare_sources(diffs, rec.sources, sim.sources, partial=cut is not None)
    _compare_files(diffs, rec.files, sim.files, partial=cut is not None)
    if _bodies(rec) == _bodies(sim):
        _compare_poses(diffs, rec, sim, _bodies(rec), steps)
    _compare_logs(diffs, rec.logs, sim.logs, cut)
    _compare_events(diffs, rec.events, sim.events, cut)
    _compare_series(diffs, "score", [(t, s) for t, s in rec.scores if _upto(t, cut)],
                    [(t, s) for t, s in sim.scores if _upto(t, cut)])
    _compare_hashes(diffs, rec.hashes, sim.hashes, cut)
    other_a = {**rec.other, S.SEE: [(r.t_capture, r.to_json()) for r in rec.sees]}
    other_b = {**sim.other, S.SEE: [(r.t_capture, r.to_json()) for r in sim.sees]}
    for topic in sorted(set(other_a) | set(other_b)):
        _compare_other(diffs, topic, other_a.get(topic, []), other_b.get(topic, []), cut)
    if cut is None:
        end = _result_time(rec)
        _json_item(diffs, end, "result", rec.result and rec.result.to_json(), sim.result and sim.result.to_json())
    diffs.sort(key=lambda d: (d.t_ns is not None, d.t_ns or 0))
    return diffs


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
            return _Span(steps, f"interrupted at {_secs(steps * STEP_NS)}")
        # The step during which the recording was aborted did not complete; stop before it (a
        # turn stuck in one call would hang the re-simulation too).
        why = f": {result.abort.message}" if result.abort is not None and result.abort.message else ""
        return _Span(max(steps - 1, 0), f"aborted at {_secs(steps * STEP_NS)}{why}")
    second = log.hashes[-1][1] if log.hashes else 0
    if not (isinstance(second, int) and 0 <= second < 1e7):
        raise MatchFileError(log.path, f"its last state hash names second {second!r}")
    return _Span(second * STEPS_PER_SECOND, f"truncated after {second} s")


def _stop_after(steps: int):
    """A should_stop for run_match that lets exactly `steps` physics steps run."""
    calls = itertools.count(1)
    return lambda: next(calls) > steps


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


@contextlib.contextmanager
def _memory_capped(extra: int | None):
    """Cap this process's address space at its current size plus `extra` bytes, then restore."""
    if not extra:
        yield
        return
    try:
        import resource

        with open("/proc/self/status") as status:
            used = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize:"))
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, OSError, StopIteration, ValueError):
        yield
        return
    limit = used + int(extra)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


# --------------------------------------------------------------------------------------------------
# Verdicts


def _verdict(name: str, head: list[str], diffs: list[Difference], span: _Span, mismatch: bool, sim_abort) -> Verdict:
    lines = list(head)
    over = "every record matches" if span.steps is None else "every record in that span matches"
    if not diffs:
        apart = " apart from the version" if mismatch else ""
        lines.append(f"{name}: identical: re-simulated from the file's own inputs alone, {over}{apart}")
        return Verdict(True, "\n".join(lines), None, [], mismatch)
    timed = [d for d in diffs if d.t_ns is not None]
    first_second = min(_second(d.t_ns) for d in timed) if timed else None
    first = next((d for d in timed if _second(d.t_ns) == first_second), diffs[0])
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
        lines.append(f"the re-simulation was aborted by the wall-clock backstop: {sim_abort.message}")
    if sys.flags.hash_randomization:
        lines.append("note: this process does not run under PYTHONHASHSEED=0, so programs whose output "
                     "depends on hash order can differ (`robocon verify` sets it)")
    texts = [d.text if d.t_ns is None else f"{_secs(d.t_ns)}: {d.text}" for d in diffs]
    if len(texts) > MAX_LISTED:
        texts = texts[:MAX_LISTED] + [f"... and {len(texts) - MAX_LISTED} more differences"]
    return Verdict(False, "\n".join(lines), first_second, texts, mismatch)


def _cannot(name: str, head: list[str], why: str) -> Verdict:
    return Verdict(False, "\n".join([*head, f"{name}: DIFFERENT: cannot re-simulate: {why}"]), None, [why], True)


# --------------------------------------------------------------------------------------------------
# Record comparisons


def _second(t_ns: int) -> int:
    """The simulated second a moment lies in, numbered like the state hashes: (s-1, s] is second s."""
    return -(-int(t_ns) // NS)


def _secs(t_ns: int) -> str:
    return f"{t_ns / NS:.3f} s"


def _times(a_ns: int, b_ns: int) -> tuple[str, str]:
    """Two different moments, shown with enough decimals to tell them apart."""
    for digits in (3, 6, 9):
        x, y = f"{a_ns / NS:.{digits}f} s", f"{b_ns / NS:.{digits}f} s"
        if x != y:
            return x, y
    return f"{a_ns} ns", f"{b_ns} ns"


def _upto(t_ns: int, cut: int | None) -> bool:
    return cut is None or t_ns <= cut


def _before(t_ns: int, cut: int | None) -> bool:
    return cut is None or t_ns < cut


def _result_time(log: MatchLog) -> int | None:
    return None if log.result is None else round(log.result.recorded_until * NS)


def _short(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _json_diff(a: Any, b: Any, where: str = "") -> tuple[str, Any, Any] | None:
    """The first place two decoded JSON values differ: (path, recorded, re-simulated), or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b), key=str):
            here = f"{where}.{key}" if where else str(key)
            if key not in a:
                return here, "<missing>", b[key]
            if key not in b:
                return here, a[key], "<missing>"
            found = _json_diff(a[key], b[key], here)
            if found:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list):
        for i, (x, y) in enumerate(zip(a, b)):
            found = _json_diff(x, y, f"{where}[{i}]")
            if found:
                return found
        if len(a) != len(b):
            return f"{where} length", len(a), len(b)
        return None
    if type(a) is not type(b):
        return where, a, b
    if isinstance(a, float) and math.isnan(a) and math.isnan(b):
        return None
    return None if a == b else (where, a, b)


def _json_item(diffs: list[Difference], t_ns, what: str, a: Any, b: Any) -> None:
    found = _json_diff(a, b)
    if found:
        path, x, y = found
        where = f"{what}.{path}" if path else what
        diffs.append(Difference(t_ns, f"{where}: recorded {_short(x)}, re-simulated {_short(y)}"))


def _compare_sources(diffs: list[Difference], a: dict, b: dict, partial: bool) -> None:
    for path in sorted(set(a) | set(b)):
        if path in a and path in b:
            if a[path] != b[path]:
                la, lb = a[path].splitlines(), b[path].splitlines()
                n = next((i for i, (x, y) in enumerate(zip(la, lb)) if x != y), min(len(la), len(lb)))
                diffs.append(Difference(None, f"source {path} differs at line {n + 1}: recorded "
                                         f"{_short(la[n] if n < len(la) else '<end>')}, re-simulated "
                                         f"{_short(lb[n] if n < len(lb) else '<end>')}"))
        elif not partial:
            side = "recorded only" if path in a else "re-simulated only"
            diffs.append(Difference(None, f"source {path}: {side} (the programs imported different modules)"))


def _compare_files(diffs: list[Difference], a: dict, b: dict, partial: bool) -> None:
    """The data files and folders the programs read (a re-simulation replays them from the file)."""
    for path in sorted(set(a) | set(b)):
        if path in a and path in b:
            if a[path] != b[path]:
                diffs.append(Difference(None, f"data file {path} differs"))
        elif not partial:
            side = "recorded only" if path in a else "re-simulated only"
            diffs.append(Difference(None, f"data file {path}: {side} (the programs read different files)"))


def _bodies(log: MatchLog) -> list[str]:
    return [f"{b.kind} {b.ident}" for b in log.scene.bodies]


def _pose_text(p) -> str:
    if np.isnan(p).any():
        return "absent"
    return f"(x {p[0]:.5f} m, y {p[1]:.5f} m, heading {math.degrees(p[2]):.3f} deg)"


def _mm(metres: float) -> str:
    mm = metres * 1000
    return f"{mm:.1f} mm" if mm >= 1 else f"{mm:.3g} mm"


def _apart(p, q) -> str:
    """How far apart two poses are: distance, and heading if it differs."""
    if np.isnan(p).any() or np.isnan(q).any():
        return "absent in one of them"
    parts = []
    gap = math.hypot(float(p[0]) - float(q[0]), float(p[1]) - float(q[1]))
    if gap:
        parts.append(f"{_mm(gap)} apart")
    turn = math.degrees(math.remainder(float(p[2]) - float(q[2]), math.tau))
    if turn:
        parts.append(f"heading {abs(turn):.3g} deg apart")
    return ", ".join(parts) or "apart by less than float32 resolution"


def _compare_poses(diffs: list[Difference], rec: MatchLog, sim: MatchLog, names: list[str], steps: int | None) -> None:
    """Per body, the first step where its pose differs, where it is in each file, and the largest
    gap; and any difference in how many steps there are."""
    sa, sb = rec.pose_steps, sim.pose_steps
    if steps is not None:
        sa, sb = sa[sa <= steps], sb[sb <= steps]
    n = min(len(sa), len(sb))
    same_steps = np.flatnonzero(sa[:n] != sb[:n])
    if len(same_steps):
        i = int(same_steps[0])
        n = i
        diffs.append(Difference(int(rec.pose_times[i]), f"pose step numbers differ: recorded step {int(sa[i])}, "
                                                    f"re-simulated step {int(sb[i])}"))
    elif len(sa) != len(sb):
        longer, which = (rec, "recorded") if len(sa) > len(sb) else (sim, "re-simulated")
        diffs.append(Difference(int(longer.pose_times[n]),
                           f"poses: recorded {len(sa)} steps, re-simulated {len(sb)}; the {which} "
                           f"match goes on to step {int(max(len(sa), len(sb)) - 1)}"))
    if n == 0:
        return
    a, b = rec.poses[:n], sim.poses[:n]
    with np.errstate(invalid="ignore"):
        differ = ~((a == b) | (np.isnan(a) & np.isnan(b)))
    moved = differ.any(axis=2)
    for j in np.flatnonzero(moved.any(axis=0)):
        k = int(np.argmax(moved[:, j]))
        gap = np.hypot(a[:, j, 0] - b[:, j, 0], a[:, j, 1] - b[:, j, 1]).astype(np.float64)
        gap = np.nan_to_num(gap, nan=-1.0)
        worst = int(np.argmax(gap))
        text = (f"{names[j]} first differs at step {int(sa[k])}: recorded {_pose_text(a[k, j])}, "
                f"re-simulated {_pose_text(b[k, j])}: {_apart(a[k, j], b[k, j])}")
        if gap[worst] > max(gap[k], 0):
            text += f"; at most {_mm(gap[worst])} apart (at {_secs(int(rec.pose_times[worst]))})"
        diffs.append(Difference(int(rec.pose_times[k]), text))


def _by_zone(items, cut):
    groups: dict[Any, list] = {}
    for item in items:
        if _before(item.t_ns, cut):
            groups.setdefault(item.zone, []).append(item)
    return groups


def _who(zone) -> str:
    return "the match" if zone is None else f"robot {zone}"


def _zones(a: dict, b: dict) -> list:
    return sorted(set(a) | set(b), key=lambda z: (z is not None, z if isinstance(z, int) else -1, repr(z)))


def _line_text(line) -> str:
    where = f" ({line.file}:{line.line})" if line.file else ""
    return f"{line.stream} {_short(line.text)}{where}"


def _compare_logs(diffs: list[Difference], a_lines, b_lines, cut) -> None:
    """Per robot, the first line of its output that differs (text, stream, time or source line)."""
    a, b = _by_zone(a_lines, cut), _by_zone(b_lines, cut)
    for zone in _zones(a, b):
        la, lb = a.get(zone, []), b.get(zone, [])
        i = next((i for i, (x, y) in enumerate(zip(la, lb)) if x != y), None)
        if i is not None:
            x, y = la[i], lb[i]
            if (x.stream, x.text, x.file, x.line) == (y.stream, y.text, y.file, y.line):
                tx, ty = _times(x.t_ns, y.t_ns)
                what = f"printed at {tx} in the recording, at {ty} re-simulated: {_line_text(x)}"
            else:
                what = f"recorded {_line_text(x)}, re-simulated {_line_text(y)}"
            diffs.append(Difference(min(x.t_ns, y.t_ns), f"{_who(zone)}'s output differs at line {i + 1}: {what}"))
        elif len(la) != len(lb):
            longer, side = (la, "recorded") if len(la) > len(lb) else (lb, "re-simulated")
            extra = longer[min(len(la), len(lb))]
            diffs.append(Difference(extra.t_ns, f"{_who(zone)}'s output: recorded {len(la)} lines, re-simulated "
                                           f"{len(lb)}; the first {side} only: {_line_text(extra)}"))


def _event_text(e) -> str:
    fields = " ".join(f"{k}={_short(v, 40)}" for k, v in sorted(e.data.items()))
    return f"{e.kind} {fields}".rstrip()


def _compare_events(diffs: list[Difference], a_events, b_events, cut) -> None:
    """Per robot (and the match's own events), the first event that differs."""
    a, b = _by_zone(a_events, cut), _by_zone(b_events, cut)
    for zone in _zones(a, b):
        ea, eb = a.get(zone, []), b.get(zone, [])
        i = next((i for i, (x, y) in enumerate(zip(ea, eb)) if x != y), None)
        if i is not None:
            x, y = ea[i], eb[i]
            if x.kind == y.kind and x.t_ns == y.t_ns:
                found = _json_diff(x.data, y.data)
                path, u, v = found if found else ("", x.data, y.data)
                what = f"{x.kind} {path}: recorded {_short(u)}, re-simulated {_short(v)}"
            elif (x.kind, x.data) == (y.kind, y.data):
                tx, ty = _times(x.t_ns, y.t_ns)
                what = f"{_event_text(x)} at {tx} in the recording, at {ty} re-simulated"
            else:
                tx, ty = _times(x.t_ns, y.t_ns) if x.t_ns != y.t_ns else (_secs(x.t_ns),) * 2
                what = f"recorded {_event_text(x)} at {tx}, re-simulated {_event_text(y)} at {ty}"
            diffs.append(Difference(min(x.t_ns, y.t_ns), f"{_who(zone)}'s events differ at event {i + 1}: {what}"))
        elif len(ea) != len(eb):
            longer, side = (ea, "recorded") if len(ea) > len(eb) else (eb, "re-simulated")
            extra = longer[min(len(ea), len(eb))]
            diffs.append(Difference(extra.t_ns, f"{_who(zone)}'s events: recorded {len(ea)}, re-simulated {len(eb)}; "
                                           f"the first {side} only: {_event_text(extra)}"))


def _compare_series(diffs: list[Difference], what: str, a: list, b: list) -> None:
    """Two time series of (t_ns, value): the first sample that differs, or the first extra one."""
    i = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), None)
    if i is not None:
        (ta, va), (tb, vb) = a[i], b[i]
        if ta != tb:
            tx, ty = _times(ta, tb)
            text = f"{what} sample {i + 1}: recorded at {tx}, re-simulated at {ty}"
        else:
            text = f"{what} at {_secs(ta)}: recorded {_short(va)}, re-simulated {_short(vb)}"
        diffs.append(Difference(min(ta, tb), text))
    elif len(a) != len(b):
        t, v = (a if len(a) > len(b) else b)[min(len(a), len(b))]
        side = "recorded" if len(a) > len(b) else "re-simulated"
        diffs.append(Difference(t, f"{what}: recorded {len(a)} samples, re-simulated {len(b)}; the first {side} "
                              f"only: {_short(v)}"))


def _compare_other(diffs: list[Difference], topic: str, a: list, b: list, cut) -> None:
    """Records of a further channel (e.g. /robocon/see), per robot when they name one."""
    def zone_of(obj):
        zone = obj.get("zone") if isinstance(obj, dict) else None
        return zone if isinstance(zone, int) and not isinstance(zone, bool) else None

    ga: dict[Any, list] = {}
    gb: dict[Any, list] = {}
    for records, groups in ((a, ga), (b, gb)):
        for t, obj in records:
            if _before(t, cut):
                groups.setdefault(zone_of(obj), []).append((t, obj))
    for zone in _zones(ga, gb):
        sa, sb = ga.get(zone, []), gb.get(zone, [])
        i = next((i for i, (x, y) in enumerate(zip(sa, sb)) if x != y), None)
        if i is not None and sa[i][0] == sb[i][0] and isinstance(sa[i][1], dict):
            found = _json_diff(sa[i][1], sb[i][1])
            if found:
                path, u, v = found
                diffs.append(Difference(sa[i][0], f"{_who(zone)}'s {topic} record {i + 1}: {path}: recorded "
                                             f"{_short(u)}, re-simulated {_short(v)}"))
                continue
        _compare_series(diffs, f"{_who(zone)}'s {topic}", sa, sb)


def _compare_hashes(diffs: list[Difference], a: list, b: list, cut) -> None:
    """The first simulated second whose state hash differs (or that only one file has)."""
    ha = {s: (t, h) for t, s, h in a if _upto(t, cut)}
    hb = {s: (t, h) for t, s, h in b if _upto(t, cut)}
    for second in sorted(set(ha) | set(hb), key=lambda s: (not isinstance(s, int), s if isinstance(s, int) else 0)):
        x, y = ha.get(second), hb.get(second)
        if x == y:
            continue
        t = (x or y)[0]
        if x is None or y is None:
            text = f"state hash of second {second}: {'re-simulated' if x is None else 'recorded'} only"
        else:
            text = (f"state hash of second {second} differs: the physics state, a robot's clock or its "
                    f"motors first differ within {second - 1}-{second} s")
        diffs.append(Difference(t, text))
        return
