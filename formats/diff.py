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
    """One difference between two matches (a recorded and a re-simulated one, or any two)."""

    t_ns: int | None            # simulated time of the difference; None for the untimed inputs
    text: str


class Sides(NamedTuple):
    """The words that name the two matches in a difference's text."""

    a: str          # before what the first match holds: "recorded" 'x'
    b: str
    at_a: str       # after a time: printed at 1.5 s "in the recording"
    at_b: str
    name_a: str     # as a name: "recorded" only, the first "recorded" only
    name_b: str


VERIFY_SIDES = Sides("recorded", "re-simulated", "in the recording", "re-simulated", "recorded", "re-simulated")
AB_SIDES = Sides("in a", "in b", "in a", "in b", "a", "b")


def compare(rec: MatchLog, sim: MatchLog, steps: int | None = None, *, ignore_version: bool = False,
            ignore_runtime: bool = False, sides: Sides = VERIFY_SIDES) -> list[Difference]:
    """Every difference between a recorded and a re-simulated match, earliest first (`sides`
    names the two in the texts: AB_SIDES for any two matches).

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
    s = sides
    _json_item(diffs, None, "inputs", a_in, b_in, s)
    _json_item(diffs, None, "scene", rec.scene.to_json(), sim.scene.to_json(), s)
    _compare_sources(diffs, rec.sources, sim.sources, partial=cut is not None, sides=s)
    _compare_files(diffs, rec.files, sim.files, partial=cut is not None, sides=s)
    if _bodies(rec) == _bodies(sim):
        _compare_poses(diffs, rec, sim, _bodies(rec), steps, s)
    _compare_logs(diffs, rec.logs, sim.logs, cut, s)
    _compare_events(diffs, rec.events, sim.events, cut, s)
    _compare_series(diffs, "score", [(t, x) for t, x in rec.scores if _upto(t, cut)],
                    [(t, x) for t, x in sim.scores if _upto(t, cut)], s)
    _compare_hashes(diffs, rec.hashes, sim.hashes, cut, s)
    _compare_series(diffs, "score change", [(c.t_ns, c.to_json()) for c in rec.score_changes if _upto(c.t_ns, cut)],
                    [(c.t_ns, c.to_json()) for c in sim.score_changes if _upto(c.t_ns, cut)], s)
    other_a = {**rec.other, S.SEE: [(r.t_capture, r.to_json()) for r in rec.sees]}
    other_b = {**sim.other, S.SEE: [(r.t_capture, r.to_json()) for r in sim.sees]}
    for topic in sorted(set(other_a) | set(other_b)):
        _compare_other(diffs, topic, other_a.get(topic, []), other_b.get(topic, []), cut, s)
    if cut is None:
        end = _result_time(rec)
        _json_item(diffs, end, "result", rec.result and rec.result.to_json(), sim.result and sim.result.to_json(), s)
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


def _json_item(diffs: list[Difference], t_ns, what: str, a: Any, b: Any, s: Sides) -> None:
    found = _json_diff(a, b)
    if found:
        path, x, y = found
        where = f"{what}.{path}" if path else what
        diffs.append(Difference(t_ns, f"{where}: {s.a} {_short(x)}, {s.b} {_short(y)}"))


def _compare_sources(diffs: list[Difference], a: dict, b: dict, partial: bool, sides: Sides) -> None:
    for path in sorted(set(a) | set(b)):
        if path in a and path in b:
            if a[path] != b[path]:
                la, lb = a[path].splitlines(), b[path].splitlines()
                n = next((i for i, (x, y) in enumerate(zip(la, lb)) if x != y), min(len(la), len(lb)))
                diffs.append(Difference(None, f"source {path} differs at line {n + 1}: {sides.a} "
                                         f"{_short(la[n] if n < len(la) else '<end>')}, {sides.b} "
                                         f"{_short(lb[n] if n < len(lb) else '<end>')}"))
        elif not partial:
            side = sides.name_a if path in a else sides.name_b
            diffs.append(Difference(None, f"source {path}: {side} only (the programs imported different modules)"))


def _compare_files(diffs: list[Difference], a: dict, b: dict, partial: bool, sides: Sides) -> None:
    """The data files and folders the programs read (a re-simulation replays them from the file)."""
    for path in sorted(set(a) | set(b)):
        if path in a and path in b:
            if a[path] != b[path]:
                diffs.append(Difference(None, f"data file {path} differs"))
        elif not partial:
            side = sides.name_a if path in a else sides.name_b
            diffs.append(Difference(None, f"data file {path}: {side} only (the programs read different files)"))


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


def _compare_poses(diffs: list[Difference], rec: MatchLog, sim: MatchLog, names: list[str], steps: int | None,
                   s: Sides) -> None:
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
        diffs.append(Difference(int(rec.pose_times[i]), f"pose step numbers differ: {s.a} step {int(sa[i])}, "
                                                    f"{s.b} step {int(sb[i])}"))
    elif len(sa) != len(sb):
        longer, which = (rec, s.name_a) if len(sa) > len(sb) else (sim, s.name_b)
        diffs.append(Difference(int(longer.pose_times[n]),
                           f"poses: {s.a} {len(sa)} steps, {s.b} {len(sb)}; the {which} "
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
        text = (f"{names[j]} first differs at step {int(sa[k])}: {s.a} {_pose_text(a[k, j])}, "
                f"{s.b} {_pose_text(b[k, j])}: {_apart(a[k, j], b[k, j])}")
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


def _compare_logs(diffs: list[Difference], a_lines, b_lines, cut, s: Sides) -> None:
    """Per robot, the first line of its output that differs (text, stream, time or source line)."""
    a, b = _zone_lines(LogLines.of(a_lines), cut), _zone_lines(LogLines.of(b_lines), cut)
    for zone in _zones(a, b):
        la, lb = a.get(zone, LogLines.of([])), b.get(zone, LogLines.of([]))
        i = next((i for i, (x, y) in enumerate(zip(la, lb)) if x != y), None)
        if i is not None:
            x, y = la[i], lb[i]
            if (x.stream, x.text, x.file, x.line) == (y.stream, y.text, y.file, y.line):
                tx, ty = _times(x.t_ns, y.t_ns)
                what = f"printed at {tx} {s.at_a}, at {ty} {s.at_b}: {_line_text(x)}"
            else:
                what = f"{s.a} {_line_text(x)}, {s.b} {_line_text(y)}"
            diffs.append(Difference(min(x.t_ns, y.t_ns), f"{_who(zone)}'s output differs at line {i + 1}: {what}"))
        elif len(la) != len(lb):
            longer, side = (la, s.name_a) if len(la) > len(lb) else (lb, s.name_b)
            extra = longer[min(len(la), len(lb))]
            diffs.append(Difference(extra.t_ns, f"{_who(zone)}'s output: {s.a} {len(la)} lines, {s.b} "
                                           f"{len(lb)}; the first {side} only: {_line_text(extra)}"))


def _event_text(e) -> str:
    fields = " ".join(f"{k}={_short(v, 40)}" for k, v in sorted(e.data.items()))
    return f"{e.kind} {fields}".rstrip()


def _compare_events(diffs: list[Difference], a_events, b_events, cut, s: Sides) -> None:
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
                what = f"{x.kind} {path}: {s.a} {_short(u)}, {s.b} {_short(v)}"
            elif (x.kind, x.data) == (y.kind, y.data):
                tx, ty = _times(x.t_ns, y.t_ns)
                what = f"{_event_text(x)} at {tx} {s.at_a}, at {ty} {s.at_b}"
            else:
                tx, ty = _times(x.t_ns, y.t_ns) if x.t_ns != y.t_ns else (seconds_text(x.t_ns),) * 2
                what = f"{s.a} {_event_text(x)} at {tx}, {s.b} {_event_text(y)} at {ty}"
            diffs.append(Difference(min(x.t_ns, y.t_ns), f"{_who(zone)}'s events differ at event {i + 1}: {what}"))
        elif len(ea) != len(eb):
            longer, side = (ea, s.name_a) if len(ea) > len(eb) else (eb, s.name_b)
            extra = longer[min(len(ea), len(eb))]
            diffs.append(Difference(extra.t_ns, f"{_who(zone)}'s events: {s.a} {len(ea)}, {s.b} {len(eb)}; "
                                           f"the first {side} only: {_event_text(extra)}"))


def _compare_series(diffs: list[Difference], what: str, a: list, b: list, s: Sides) -> None:
    """Two time series of (t_ns, value): the first sample that differs, or the first extra one."""
    i = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), None)
    if i is not None:
        (ta, va), (tb, vb) = a[i], b[i]
        if ta != tb:
            tx, ty = _times(ta, tb)
            text = f"{what} sample {i + 1}: {s.a} at {tx}, {s.b} at {ty}"
        else:
            text = f"{what} at {seconds_text(ta)}: {s.a} {_short(va)}, {s.b} {_short(vb)}"
        diffs.append(Difference(min(ta, tb), text))
    elif len(a) != len(b):
        t, v = (a if len(a) > len(b) else b)[min(len(a), len(b))]
        side = s.name_a if len(a) > len(b) else s.name_b
        diffs.append(Difference(t, f"{what}: {s.a} {len(a)} samples, {s.b} {len(b)}; the first {side} "
                              f"only: {_short(v)}"))


def _compare_other(diffs: list[Difference], topic: str, a: list, b: list, cut, s: Sides) -> None:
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
                diffs.append(Difference(sa[i][0], f"{_who(zone)}'s {topic} record {i + 1}: {path}: {s.a} "
                                             f"{_short(u)}, {s.b} {_short(v)}"))
                continue
        _compare_series(diffs, f"{_who(zone)}'s {topic}", sa, sb, s)


def _compare_hashes(diffs: list[Difference], a: list, b: list, cut, sides: Sides) -> None:
    """The first simulated second whose state hash differs (or that only one file has)."""
    ha = {s: (t, h) for t, s, h in a if _upto(t, cut)}
    hb = {s: (t, h) for t, s, h in b if _upto(t, cut)}
    for second in sorted(set(ha) | set(hb), key=lambda s: (not isinstance(s, int), s if isinstance(s, int) else 0)):
        x, y = ha.get(second), hb.get(second)
        if x == y:
            continue
        t = (x or y)[0]
        if x is None or y is None:
            text = f"state hash of second {second}: {sides.name_b if x is None else sides.name_a} only"
        else:
            text = (f"state hash of second {second} differs: the physics state, a robot's clock or its "
                    f"motors first differ within {second - 1}-{second} s")
        diffs.append(Difference(t, text))
        return


# -- two matches by time: where they part -------------------------------------------------------

DIVERGENCE_WINDOW_NS = NS   # what differs within this long of the first moment is "there"
DIVERGENCE_LINES = 12       # at most this many of those are named


class Divergence(NamedTuple):
    """Where two matches first part, compared by time, not by bytes: their inputs may differ (two
    versions of a program are the point), and what counts is what happens in them."""

    t_ns: int | None             # the first moment a timed record differs; None: they play the same
    here: list[Difference]       # what differs from then to DIVERGENCE_WINDOW_NS later, earliest first
    later: list[Difference]      # every timed difference after those
    hash_second: int | None      # the first second whose state hash differs (None: none does)
    inputs: list[Difference]     # how their inputs differ (programs, configs, scene): untimed

    @property
    def same(self) -> bool:
        return self.t_ns is None


def first_divergence(a: MatchLog, b: MatchLog, sides: Sides = AB_SIDES) -> Divergence:
    """The first moment matches a and b part and what differs there. The state hashes say in
    which second the simulations first part; the first differing pose, print, event, see() or
    score says when it shows (a hash can part a little before anything visible does)."""
    diffs = compare(a, b, sides=sides, ignore_version=True, ignore_runtime=True)
    hashes: list[Difference] = []
    _compare_hashes(hashes, a.hashes, b.hashes, None, sides)
    inputs = [d for d in diffs if d.t_ns is None]
    visible = [d for d in diffs if d.t_ns is not None and d not in hashes]
    hash_second = second_of(hashes[0].t_ns) if hashes else None
    if visible:
        t0 = visible[0].t_ns
    elif hashes:
        t0, visible = hashes[0].t_ns, hashes
    else:
        return Divergence(None, [], [], hash_second, inputs)
    near = [d for d in visible if d.t_ns < t0 + DIVERGENCE_WINDOW_NS]
    return Divergence(t0, near[:DIVERGENCE_LINES], near[DIVERGENCE_LINES:] + visible[len(near):], hash_second,
                      inputs)


def divergence_report(div: Divergence, names: tuple[str, str] = ("a", "b")) -> list[str]:
    """The lines `robocon diff` prints for a divergence between files named `names`."""
    lines = [f"a = {names[0]}, b = {names[1]}"]
    for d in div.inputs[:3]:
        lines.append(f"inputs: {d.text}")
    if len(div.inputs) > 3:
        lines.append(f"inputs: ... and {len(div.inputs) - 3} more differences")
    if div.same:
        lines.append("they play the same match: no pose, print, event, see(), score or state hash differs")
        return lines
    if div.hash_second is not None:
        lines.append(f"the state hashes part in second {div.hash_second} "
                     f"({div.hash_second - 1}-{div.hash_second} s)")
    lines.append(f"first divergence at {seconds_text(div.t_ns)}:")
    lines += [f"  {seconds_text(d.t_ns)}  {d.text}" for d in div.here]
    if div.later:
        lines.append(f"and {len(div.later)} more difference{'s' if len(div.later) != 1 else ''} later, "
                     f"up to {seconds_text(max(d.t_ns for d in div.later))}")
    return lines
