"""Record-by-record comparison of two matches: the first moment they part and what differs.

`compare(a, b)` lists every difference between two read match files, earliest first: the inputs,
scene and sources; per body the first step its pose differs; per robot its first differing line
of output and event; the scores, state hashes, see() records and the result. `robocon verify`
compares a file with its re-simulation through it (the words are "recorded" and "re-simulated").
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from . import schema as S
from .loglines import LogLines
from .reader import MatchLog
from .units import NS, STEP_NS


class Difference(NamedTuple):
    """One difference between a recorded and a re-simulated match."""

    t_ns: int | None            # simulated time of the difference; None for the untimed inputs
    text: str


def compare(rec: MatchLog, sim: MatchLog, steps: int | None = None, *, ignore_version: bool = False,
            ignore_runtime: bool = False) -> list[Difference]:
    """Every difference between a recorded and a re-simulated match, earliest first.

    steps: compare only the first `steps` physics steps (a file that ended early): poses, scores
    and hashes up to that time, robot output and events strictly before it (what the end of a
    recording flushes is not part of the match), and not the result. ignore_version and
    ignore_runtime leave robocon's version and the runtime's versions out of the inputs compared
    (a re-simulation under other versions says so once, not as a difference).
    """
    cut = None if steps is None else steps * STEP_NS
    diffs: list[Difference] = []
    a_in, b_in = dict(rec.inputs), dict(sim.inputs)
    for key, ignored in (("version", ignore_version), ("runtime", ignore_runtime)):
        if ignored:
            a_in.pop(key, None)
            b_in.pop(key, None)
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
    _compare_series(diffs, "score change", [(c.t_ns, c.to_json()) for c in rec.score_changes if _upto(c.t_ns, cut)],
                    [(c.t_ns, c.to_json()) for c in sim.score_changes if _upto(c.t_ns, cut)])
    other_a = {**rec.other, S.SEE: [(r.t_capture, r.to_json()) for r in rec.sees]}
    other_b = {**sim.other, S.SEE: [(r.t_capture, r.to_json()) for r in sim.sees]}
    for topic in sorted(set(other_a) | set(other_b)):
        _compare_other(diffs, topic, other_a.get(topic, []), other_b.get(topic, []), cut)
    if cut is None:
        end = _result_time(rec)
        _json_item(diffs, end, "result", rec.result and rec.result.to_json(), sim.result and sim.result.to_json())
    diffs.sort(key=lambda d: (d.t_ns is not None, d.t_ns or 0))
    return diffs


def second_of(t_ns: int) -> int:
    """The simulated second a moment lies in, numbered like the state hashes: (s-1, s] is second s."""
    return -(-int(t_ns) // NS)


def seconds_text(t_ns: int) -> str:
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
            text += f"; at most {_mm(gap[worst])} apart (at {seconds_text(int(rec.pose_times[worst]))})"
        diffs.append(Difference(int(rec.pose_times[k]), text))


def _by_zone(items, cut):
    groups: dict[Any, list] = {}
    for item in items:
        if _before(item.t_ns, cut):
            groups.setdefault(item.zone, []).append(item)
    return groups


def _zone_lines(lines: LogLines, cut) -> dict[int, LogLines]:
    """Each robot's printed lines before the cut (decoded only when compared)."""
    before = np.ones(len(lines), bool) if cut is None else lines.t_ns < cut
    return {int(z): lines.select(np.flatnonzero(before & (lines.zone == z))) for z in np.unique(lines.zone[before])}


def _who(zone) -> str:
    return "the match" if zone is None else f"robot {zone}"


def _zones(a: dict, b: dict) -> list:
    return sorted(set(a) | set(b), key=lambda z: (z is not None, z if isinstance(z, int) else -1, repr(z)))


def _line_text(line) -> str:
    where = f" ({line.file}:{line.line})" if line.file else ""
    return f"{line.stream} {_short(line.text)}{where}"


def _compare_logs(diffs: list[Difference], a_lines, b_lines, cut) -> None:
    """Per robot, the first line of its output that differs (text, stream, time or source line)."""
    a, b = _zone_lines(LogLines.of(a_lines), cut), _zone_lines(LogLines.of(b_lines), cut)
    for zone in _zones(a, b):
        la, lb = a.get(zone, LogLines.of([])), b.get(zone, LogLines.of([]))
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
                tx, ty = _times(x.t_ns, y.t_ns) if x.t_ns != y.t_ns else (seconds_text(x.t_ns),) * 2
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
            text = f"{what} at {seconds_text(ta)}: recorded {_short(va)}, re-simulated {_short(vb)}"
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
