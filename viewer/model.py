"""MatchView: a match file's contents indexed by time for the viewer (no viser, no engine).

Everything the viewer asks per frame or per seek is answered here with numpy arrays and
searchsorted: which pose frame is shown at a time, the next/previous event (print, see, error,
score change) for one robot or for all, each robot's console up to a time, the score at a time,
the vision records around a time. Times are int64 nanoseconds of match time throughout.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from robocon.formats.loglines import STREAMS, LogLines
from robocon.formats.reader import MatchLog
from robocon.formats.records import (BreakdownItem, ChangeReason, ErrorRecord, Event, EventKind, LogLine, Result,
                                     RobotStatus, SceneRobot, ScoreChange, ScoredFor, SeeRecord, Status, Stream)
from robocon.formats.summary import match_duration
from robocon.formats.text import bidi_safe
from robocon.formats.units import NS, TEAMS, team_name, token_name

KINDS = ("print", "see", "error", "score")
# Where a timeline mark points back to.
_SRC_LOG, _SRC_EVENT, _SRC_SEE, _SRC_SCORE = 0, 1, 2, 3
_TRACEBACK = np.int8(STREAMS.index(Stream.TRACEBACK))   # a printed line's stream code for a traceback
# Lifecycle events shown in a robot's console besides its printed lines.
_CONSOLE_EVENTS = (EventKind.STARTED, EventKind.FINISHED, EventKind.CRASHED, EventKind.DROPPED, EventKind.ABORTED,
                   EventKind.EVENTS_DROPPED)


@dataclass(frozen=True)
class Mark:
    """One place on the timeline to jump to."""

    t_ns: int
    zone: int | None  # the robot (or team, for a score change); None for match-wide marks
    kind: str  # one of KINDS
    text: str  # a one-line description


@dataclass(frozen=True)
class ConsoleLine:
    """One line of a robot's console: a printed line or a lifecycle note."""

    t_ns: int
    stream: str  # "stdout", "stderr", "traceback", "status" or "error"
    text: str
    where: str  # "file:line" of the code that printed it, or ""


@dataclass(frozen=True)
class RobotState:
    """What a robot is doing at a time: status "waiting" or a RobotStatus."""

    zone: int
    program: str
    status: str
    detail: str  # e.g. "exit code 0" or "ZeroDivisionError at bot.py:5: division by zero"
    error: ErrorRecord | None  # the crash's
    error_t_ns: int | None


@dataclass(frozen=True)
class ScoreEvent:
    """One team's score changing at a score sample, and why (the file's score changes)."""

    t_ns: int
    team: int
    before: int
    after: int
    causes: tuple[str, ...]  # one sentence per token (or left-zone point) that moved this team's score

    @property
    def text(self) -> str:
        """"team 1 green +3 (11 → 14): token 45 (gold of team 1) now in zone 1"."""
        head = f"team {team_name(self.team)} {self.after - self.before:+d} ({self.before} → {self.after})"
        return head + (": " + "; ".join(self.causes) if self.causes else "")


@dataclass(frozen=True)
class FinalLine:
    """One line of the final breakdown and the moment it was earned (None: not known, e.g. a file
    written before score changes were recorded)."""

    item: BreakdownItem
    earned_ns: int | None
    text: str  # "token 45 (gold of team 1) in zone 1: +7 to team 1 green"


def token_text(code: int) -> str:
    """"token 45 (gold of team 1)", "token 33 (ore)"."""
    code = int(code)
    return f"token {code} ({token_name(code)})"


def _robots(zones) -> str:
    zones = [str(z) for z in zones]
    listed = zones[0] if len(zones) == 1 else ", ".join(zones[:-1]) + " and " + zones[-1]
    return ("robot " if len(zones) == 1 else "robots ") + listed


def change_text(change: ScoreChange) -> str:
    """What happened to a token (or a team's robot) at a score change, in words: "token 45 (gold of
    team 1) now in zone 1", "token 36 (ore) controlled by robots 1 and 3: it scores nothing"."""
    if change.code is None:
        team = change.after.team if change.after is not None else None
        return f"robot {team} has been entirely outside its zone (the left-zone point)"
    why = set(change.why)
    parts = []
    if ChangeReason.LEFT_ZONE in why and change.was_zone is not None:
        parts.append(f"out of zone {change.was_zone}")
    if ChangeReason.ENTERED_ZONE in why and change.zone is not None:
        parts.append(f"now in zone {change.zone}")
    if ChangeReason.VOIDED in why and change.by:
        parts.append(f"controlled by {_robots(change.by)}: it scores nothing")
    else:
        gained = sorted(set(change.by) - set(change.was_by))
        lost = sorted(set(change.was_by) - set(change.by))
        if gained:
            parts.append(f"now controlled by {_robots(gained)}")
        if lost:
            parts.append(f"no longer controlled by {_robots(lost)}")
    if not parts:  # a reason of a later version, or none given
        after = change.after
        parts.append("scores nothing now" if after is None else f"scores {after.points:+d} ({after.kind})")
    return f"{token_text(change.code)} " + ", ".join(parts)


def outcome_text(scores: Mapping[int, int]) -> str:
    """Who won, in words: "2 red wins with 24" or "a tie at 18 between 0 yellow, 1 green, 2 red
    and 3 blue" (every team in `scores` counts, those without a robot too)."""
    if not scores:
        return "nobody scored"
    best = max(scores.values())
    top = [team_name(team) for team in sorted(scores) if scores[team] == best]
    if len(top) == 1:
        return f"{top[0]} wins with {best}"
    names = ", ".join(top[:-1]) + " and " + top[-1]
    return f"a tie at {best} between {names}"


def scores_text(scores: Mapping[int, int]) -> str:
    """"0 yellow 18 \u00b7 1 green 14 \u00b7 2 red 24 \u00b7 3 blue 18"."""
    return " \u00b7 ".join(f"{team_name(team)} {scores[team]}" for team in sorted(scores))


def item_text(item: BreakdownItem) -> str:
    """A final breakdown line in words."""
    if item.code is None:
        return f"robot {item.team} left its zone: {item.points:+d} to team {team_name(item.team)}"
    what = token_text(item.code)
    if item.kind == ScoredFor.VOID:
        return f"{what} controlled by two or more robots: void, it scores nothing"
    how = {ScoredFor.ZONE: f"in zone {item.team}", ScoredFor.CONTROL: f"controlled by robot {item.team}"}.get(
        item.kind, str(item.kind))
    team = "nobody" if item.team is None else f"team {team_name(item.team)}"
    return f"{what} {how}: {item.points:+d} to {team}"


def camera_thresholds(inputs: dict) -> dict[int, float]:
    """zone -> the camera's min_pixels (a marker's black square needs that many pixels on its
    shortest side to be found), from a match file's inputs; robots whose config does not say are
    left out."""
    out = {}
    robots = (inputs.get("config") or {}).get("robots") if isinstance(inputs, dict) else None
    for robot in robots if isinstance(robots, list) else []:
        try:
            value = robot["config"]["camera"]["min_pixels"]
            if isinstance(robot["zone"], int) and isinstance(value, (int, float)):
                out[robot["zone"]] = float(value)
        except (KeyError, TypeError):
            continue
    return out


def _where(file: str | None, line: int | None) -> str:
    if not file:
        return ""
    return f"{file}:{line}" if line else str(file)


def _error_detail(error: ErrorRecord | None) -> str:
    if error is None:
        return str(RobotStatus.CRASHED)
    where = _where(error.file, error.line)
    text = error.type or "Error"
    if where:
        text += f" at {where}"
    if error.message:
        text += f": {error.message}"
    return text


def _short(text: str, limit: int = 80) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 1] + "\u2026"


def _shown_see(rec: SeeRecord) -> SeeRecord:
    """A see() record with the texts of its markers (reasons, faces) bidi_safe: they become labels."""
    def shown(m: dict) -> dict:
        return {k: bidi_safe(v) if isinstance(v, str) else v for k, v in m.items()}

    seen, rejected = tuple(shown(m) for m in rec.seen), tuple(shown(m) for m in rec.rejected)
    if (seen, rejected) == (rec.seen, rec.rejected):
        return rec
    return SeeRecord(rec.zone, rec.t_capture, rec.t_return, rec.res, rec.camera, seen, rejected)


def _spliced(base: np.ndarray, at: np.ndarray, values: np.ndarray) -> np.ndarray:
    """np.insert(base, at, values) for ascending `at`, by slices when they are few against a large
    base (a printed-line flood: a few copies of it instead of np.insert's masks over it)."""
    if len(at) > 4096 or len(at) * 1000 > len(base):
        return np.insert(base, at, values)
    out = np.empty(len(base) + len(at), base.dtype)
    prev = 0
    for k, a in enumerate(at.tolist()):
        out[prev + k:a + k] = base[prev:a]
        out[a + k] = values[k]
        prev = a
    out[prev + len(at):] = base[prev:]
    return out


def _ascending(t: np.ndarray) -> bool:
    return not (len(t) > 1 and (t[1:] < t[:-1]).any())


def _distinct(t: np.ndarray) -> np.ndarray:
    """The distinct values of ascending `t` (t itself when they are already)."""
    if len(t) < 2 or (t[1:] != t[:-1]).all():
        return t
    return t[np.concatenate([[True], t[1:] != t[:-1]])]


def _merged(t_a: np.ndarray, a: np.ndarray, t_b: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(times, values) of two time-ordered series merged in time order, a's before b's at equal
    times (a may have millions of entries, b a few: b is inserted)."""
    if not (_ascending(t_a) and _ascending(t_b)):
        times, values = np.concatenate([t_a, t_b]), np.concatenate([a, b])
        order = np.lexsort((np.arange(len(times)) >= len(t_a), times))
        return times[order], values[order]
    at = np.searchsorted(t_a, t_b, "right")
    return _spliced(t_a, at, t_b), _spliced(a, at, b)


class MatchView:
    """A MatchLog indexed for playback. Build once per (re-)read of the file; read-only after."""

    def __init__(self, log: MatchLog):
        self.log = log
        self.lines = LogLines.of(log.logs)  # printed lines, decoded when shown
        self.scene = log.scene
        self.bodies = list(log.scene.bodies)
        # Texts that reach the page unescaped (labels, menus) with their bidi overrides shown.
        self.robots = [r if not r.program or bidi_safe(r.program) == r.program
                       else SceneRobot(r.zone, bidi_safe(r.program), r.camera)
                       for r in sorted(log.scene.robots, key=lambda r: r.zone)]
        self.zones = [r.zone for r in self.robots]
        self.times = np.asarray(log.pose_times, np.int64)
        self.poses = log.poses
        self.n_frames = len(self.times)
        self.start_ns = int(self.times[0]) if self.n_frames else 0
        self.end_ns = int(self.times[-1]) if self.n_frames else 0
        self.duration = match_duration(log)
        self.min_pixels = camera_thresholds(log.inputs)
        self._index_scores()
        self._index_sees()
        self._index_lines()
        self._index_console()
        self._index_marks()
        self._mark_cache: dict[tuple, np.ndarray] = {}

    # -- frames and stepping -----------------------------------------------------------------

    def clamp(self, t_ns: int) -> int:
        return int(min(max(int(t_ns), self.start_ns), self.end_ns))

    def frame_at(self, t_ns: int) -> int:
        """Index of the pose frame shown at t: the last physics step at or before t."""
        if not self.n_frames:
            return 0
        i = int(np.searchsorted(self.times, int(t_ns), "right")) - 1
        return min(max(i, 0), self.n_frames - 1)

    def step_frames(self, t_ns: int, n: int) -> int:
        """The cursor n frames on from t (n < 0 goes back); a cursor between two frames first
        snaps back to the frame it shows."""
        if not self.n_frames:
            return 0
        i = self.frame_at(t_ns)
        if n < 0 and int(self.times[i]) < t_ns:
            n += 1
        return int(self.times[min(max(i + n, 0), self.n_frames - 1)])

    def step_seconds(self, t_ns: int, seconds: float) -> int:
        return self.clamp(int(t_ns) + round(seconds * NS))

    # -- scores ------------------------------------------------------------------------------

    def _index_scores(self) -> None:
        samples = self.log.scores
        self.score_times = np.asarray([t for t, _ in samples], np.int64)
        self.score_values = np.zeros((len(samples), len(TEAMS)), np.int64)
        for k, (_, scores) in enumerate(samples):
            for team in TEAMS:
                self.score_values[k, team] = int(scores.get(team, 0))
        self.score_changes: list[ScoreChange] = sorted(self.log.score_changes, key=lambda c: c.t_ns)
        changes_at: dict[int, list[ScoreChange]] = {}
        for change in self.score_changes:
            changes_at.setdefault(change.t_ns, []).append(change)
        # One ScoreEvent per team whose score moved at a sample, with the changes that moved it.
        self.score_events: list[ScoreEvent] = []
        self._score_event_at: dict[tuple[int, int], ScoreEvent] = {}
        previous = np.zeros(len(TEAMS), np.int64)
        for k in range(len(self.score_times)):
            t = int(self.score_times[k])
            for team in np.flatnonzero(self.score_values[k] != previous).tolist():
                moving = [(c, c.deltas().get(team, 0)) for c in changes_at.get(t, ())]
                moving = [(c, d) for c, d in moving if d]
                causes = tuple(change_text(c) + (f" ({d:+d})" if len(moving) > 1 else "") for c, d in moving)
                event = ScoreEvent(t, team, int(previous[team]), int(self.score_values[k, team]), causes)
                self.score_events.append(event)
                self._score_event_at[(t, team)] = event
            previous = self.score_values[k]
        self._score_event_times = np.asarray([e.t_ns for e in self.score_events], np.int64)

    def score_series(self) -> tuple[np.ndarray, np.ndarray]:
        """(times ns (n + 1,), scores (n + 1, 4)): every team's score from the start of the match
        (all 0) through every sample, for a plot of the score over time."""
        times = np.concatenate([[min(self.start_ns, int(self.score_times[0]) if len(self.score_times) else 0)],
                                self.score_times]).astype(np.int64)
        values = np.concatenate([np.zeros((1, len(TEAMS)), np.int64), self.score_values])
        return times, values

    def score_events_upto(self, t_ns: int, limit: int = 4) -> list[ScoreEvent]:
        """The last `limit` score events at or before t, the newest first."""
        n = int(np.searchsorted(self._score_event_times, int(t_ns), "right"))
        return self.score_events[max(0, n - limit):n][::-1]

    def final_lines(self) -> list[FinalLine]:
        """The final breakdown, each line with the moment it was earned: the last score change
        that gave its token (or its team's left-zone point) what it scores at the end."""
        result = self.final
        if result is None:
            return []
        out = []
        for item in result.breakdown:
            earned = None
            for change in reversed(self.score_changes):
                if change.code == item.code and (item.code is not None or
                                                 (change.after is not None and change.after.team == item.team)):
                    earned = change.t_ns if change.after == item else None
                    break
            out.append(FinalLine(item, earned, item_text(item)))
        return out

    def score_at(self, t_ns: int) -> dict[int, int]:
        """Every team's score at t: the last sample at or before t (all 0 before the first)."""
        k = int(np.searchsorted(self.score_times, int(t_ns), "right")) - 1
        if k < 0:
            return {team: 0 for team in TEAMS}
        return {team: int(self.score_values[k, team]) for team in TEAMS}

    @property
    def final(self) -> Result | None:
        """The file's final result, or None if it has none."""
        return self.log.result

    # -- vision records ----------------------------------------------------------------------

    def _index_sees(self) -> None:
        self.sees: list[SeeRecord] = [_shown_see(rec) for rec in sorted(self.log.sees, key=lambda rec: rec.t_capture)]
        self.see_times = np.asarray([rec.t_capture for rec in self.sees], np.int64)
        self.see_zones = np.asarray([rec.zone for rec in self.sees], np.int64)
        self._see_by_zone = {z: np.flatnonzero(self.see_zones == z) for z in set(self.see_zones.tolist())}

    def latest_see(self, zone: int, t_ns: int, window_ns: int = NS) -> SeeRecord | None:
        """The robot's last see() captured at or before t and less than window_ns before it."""
        idx = self._see_by_zone.get(zone)
        if idx is None or not len(idx):
            return None
        k = int(np.searchsorted(self.see_times[idx], int(t_ns), "right")) - 1
        if k < 0:
            return None
        i = int(idx[k])
        return self.sees[i] if int(t_ns) - int(self.see_times[i]) < window_ns else None

    def seen_recently(self, t_ns: int, window_ns: int = NS) -> tuple[frozenset, frozenset]:
        """(wall marker codes, token body indices) returned by any see() captured in
        (t - window, t]."""
        lo = int(np.searchsorted(self.see_times, int(t_ns) - window_ns, "right"))
        hi = int(np.searchsorted(self.see_times, int(t_ns), "right"))
        codes, bodies = set(), set()
        for rec in self.sees[lo:hi]:
            for m in rec.seen:
                if m.get("body") is None:
                    codes.add(int(m["code"]))
                else:
                    bodies.add(int(m["body"]))
        return frozenset(codes), frozenset(bodies)

    # -- consoles and robot state ------------------------------------------------------------

    def _index_lines(self) -> None:
        # The lines in time order: line_order[j] is the j-th (None: they are in order already, as
        # the reader gives them; lines made by hand may not be).
        times = self.lines.t_ns
        self._line_order = None if _ascending(times) else np.argsort(times, kind="stable")
        self._line_t = times if self._line_order is None else times[self._line_order]
        self._zone_row_cache: dict[int, np.ndarray] = {}
        self._line_time_cache: dict[tuple, np.ndarray] = {}
        self._traceback_cache: dict[int | None, bool] = {}

    def _index_console(self) -> None:
        # A robot's console is its printed lines (decoded only when shown) and its lifecycle notes,
        # in time order; per robot an array of times and one of entries: k >= 0 is printed line k,
        # k < 0 is note -k - 1 of self._notes.
        lines = self.lines
        self._notes: list[ConsoleLine] = []
        note_zone, note_t = [], []
        self._crashes: dict[int, Event] = {}
        self._finishes: dict[int, Event] = {}
        self.warnings: list[Event] = []
        for e in self.log.events:
            if e.kind == EventKind.WARNING:
                self.warnings.append(e)
            if e.zone is None or e.kind not in _CONSOLE_EVENTS:
                continue
            if e.kind == EventKind.CRASHED:
                self._crashes.setdefault(e.zone, e)
                entry = ConsoleLine(e.t_ns, "error", "program crashed: " + _error_detail(e.error), "")
            elif e.kind == EventKind.FINISHED:
                self._finishes.setdefault(e.zone, e)
                code = e.data.get("exit_code", 0)
                entry = ConsoleLine(e.t_ns, "status", f"program finished (exit code {code})", "")
            elif e.kind == EventKind.DROPPED:
                entry = ConsoleLine(e.t_ns, "error", f"{e.data.get('lines', '?')} printed lines were dropped "
                                                     "(over the per-robot cap)", "")
            elif e.kind == EventKind.EVENTS_DROPPED:
                entry = ConsoleLine(e.t_ns, "error", f"{e.data.get('events', '?')} events (motor, servo, GPIO writes) "
                                                     f"in second {e.data.get('second', '?')} were not recorded "
                                                     "(over the per-robot cap a second)", "")
            elif e.kind == EventKind.ABORTED:
                entry = ConsoleLine(e.t_ns, "error", "recording aborted: " + str(e.data.get("message", "")),
                                    _where(e.data.get("file"), e.data.get("line")))
            else:
                entry = ConsoleLine(e.t_ns, "status", f"program started: {e.data.get('program', '')}", "")
            self._notes.append(entry)
            note_zone.append(e.zone)
            note_t.append(e.t_ns)
        note_zone, note_t = np.asarray(note_zone, np.int64), np.asarray(note_t, np.int64)
        # Per robot, its lines' times and entries and its notes' (the two kept apart, a flood's
        # million lines not copied into one merged array): console_window merges only the tail it
        # shows. A robot whose lines or notes are not in time order (made by hand) is merged whole.
        self._console: dict[int, tuple[np.ndarray, ...]] = {}
        empty = np.zeros(0, np.int64)
        for zone in sorted(set(self.zones) | set(np.unique(lines.zone).tolist()) | set(note_zone.tolist())):
            mine = np.flatnonzero(lines.zone == zone).astype(np.int32)
            if self._line_order is None:  # a robot's lines in file order are its lines in time order
                self._zone_row_cache[zone] = mine
            notes = np.flatnonzero(note_zone == zone).astype(np.int32)
            t_lines, t_notes = lines.t_ns[mine], note_t[notes]
            if _ascending(t_lines) and _ascending(t_notes):
                self._console[zone] = (t_lines, mine, t_notes, -notes - 1)
            else:
                self._console[zone] = (*_merged(t_lines, mine, t_notes, -notes - 1), empty, empty.astype(np.int32))

    def _console_line(self, k: int) -> ConsoleLine:
        """Console entry k (see console_window): a printed line (k >= 0) or a lifecycle note."""
        if k < 0:
            return self._notes[-k - 1]
        line = self.lines[k]
        return ConsoleLine(line.t_ns, line.stream, line.text, _where(line.file, line.line))

    def console_count(self, zone: int, t_ns: int) -> int:
        """How many console lines robot `zone` has at time t (those at or before t)."""
        parts = self._console.get(zone)
        if parts is None:
            return 0
        t_lines, _, t_notes, _ = parts
        return int(np.searchsorted(t_lines, int(t_ns), "right")) + int(np.searchsorted(t_notes, int(t_ns), "right"))

    def console_lines(self, zone: int) -> list[ConsoleLine]:
        """Every console line of robot `zone`, in time order."""
        parts = self._console.get(zone)
        if parts is None:
            return []
        _, entries = _merged(*parts)
        return [self._console_line(int(k)) for k in entries]

    def console(self, zone: int, t_ns: int, limit: int = 200) -> tuple[list[ConsoleLine], int]:
        """(the last `limit` console lines of robot `zone` at or before t, how many there are)."""
        entries, n = self.console_window(zone, t_ns, limit)
        return [self._console_line(k) for k in entries], n

    def console_window(self, zone: int, t_ns: int, limit: int = 200) -> tuple[list[int], int]:
        """(keys of the last `limit` console lines of robot `zone` at or before t, how many there
        are): console_entry(key) is the line. A key names the same line for as long as this view
        lives, so that a caller can keep what it made of a line (the viewer, its HTML row)."""
        parts = self._console.get(zone)
        if parts is None:
            return [], 0
        t_lines, lines, t_notes, notes = parts
        nl = int(np.searchsorted(t_lines, int(t_ns), "right"))
        nn = int(np.searchsorted(t_notes, int(t_ns), "right"))
        # The last `limit` of the merge are among the last `limit` of each part.
        a, b = max(0, nl - limit), max(0, nn - limit)
        _, entries = _merged(t_lines[a:nl], lines[a:nl], t_notes[b:nn], notes[b:nn])
        return entries[max(0, len(entries) - limit):].tolist(), nl + nn

    def console_entry(self, key: int) -> ConsoleLine:
        """The console line a console_window key names."""
        return self._console_line(int(key))

    def robot_state(self, zone: int, t_ns: int) -> RobotState:
        program = next((r.program or "" for r in self.robots if r.zone == zone), "")
        crash, finish = self._crashes.get(zone), self._finishes.get(zone)
        if crash is not None and crash.t_ns <= t_ns:
            return RobotState(zone, program, RobotStatus.CRASHED, _error_detail(crash.error), crash.error, crash.t_ns)
        if finish is not None and finish.t_ns <= t_ns:
            return RobotState(zone, program, RobotStatus.FINISHED, f"exit code {finish.data.get('exit_code', 0)}",
                              None, None)
        return RobotState(zone, program, RobotStatus.RUNNING if t_ns >= self.start_ns else "waiting", "", None, None)

    def robot_changes(self, zone: int) -> list[tuple[int, RobotState]]:
        """[(t_ns, state from t on)]: every time robot `zone`'s state changes (start, finish, crash)."""
        times = sorted({self.start_ns} | {e.t_ns for e in (self._crashes.get(zone), self._finishes.get(zone))
                                            if e is not None})
        out: list[tuple[int, RobotState]] = []
        for t in times:
            state = self.robot_state(zone, t)
            if not out or out[-1][1] != state:
                out.append((t, state))
        return out

    def crashes_upto(self, t_ns: int) -> list[Event]:
        """The robots' crash events at or before t, in time order."""
        return sorted((e for e in self._crashes.values() if e.t_ns <= t_ns), key=lambda e: (e.t_ns, e.zone))

    # -- timeline marks ----------------------------------------------------------------------
    # The marks are the printed lines (millions, in a flood) and the few others (crashes, aborts,
    # see() calls, score changes), kept apart: the lines straight from their arrays, the others as
    # small arrays of their own in time order. Merged, they run in time order with the others after
    # the lines at the same time; a filtered merge is made only when asked for (mark_arrays, marks),
    # and next/prev mark, marks_at and the event strip search the two sorted parts instead.

    def _index_marks(self) -> None:
        t, zone, kind, src, idx = [], [], [], [], []

        def add(t_ns, z, k, s, i):
            t.append(int(t_ns)), zone.append(-1 if z is None else int(z)), kind.append(KINDS.index(k))
            src.append(s), idx.append(i)

        for i, e in enumerate(self.log.events):
            if e.kind in (EventKind.CRASHED, EventKind.ABORTED):
                add(e.t_ns, e.zone, "error", _SRC_EVENT, i)
        for i, rec in enumerate(self.sees):
            add(self.see_times[i], rec.zone, "see", _SRC_SEE, i)
        previous = np.zeros(len(TEAMS), np.int64)
        for k in range(len(self.score_times)):
            for team in np.flatnonzero(self.score_values[k] != previous).tolist():
                add(self.score_times[k], team, "score", _SRC_SCORE, k)
            previous = self.score_values[k]
        order = np.lexsort((np.asarray(src, np.int64), np.asarray(t, np.int64))) if t else np.zeros(0, np.int64)
        self._other_t = np.asarray(t, np.int64)[order]
        self._other_zone = np.asarray(zone, np.int8)[order]
        self._other_kind = np.asarray(kind, np.int8)[order]
        self._other_src = np.asarray(src, np.int8)[order]
        self._other_idx = np.asarray(idx, np.int32)[order]

    def _line_column(self, values: np.ndarray) -> np.ndarray:
        """A per-line array in the lines' time order."""
        return values if self._line_order is None else values[self._line_order]

    def _line_kinds(self) -> np.ndarray:
        """The mark kind of each line in time order: error for a traceback, else print."""
        return np.where(self._line_column(self.lines.stream) == _TRACEBACK, np.int8(KINDS.index("error")),
                        np.int8(KINDS.index("print")))

    def _line_mask(self, zone: int | None, kind: str | None, lo: int = 0, hi: int | None = None) -> np.ndarray | None:
        """Which lines (in time order, of positions lo:hi) are marks of `zone` and `kind`: a bool
        array, or None for all of them."""
        if kind is not None and kind not in ("print", "error"):
            return np.zeros(len(self._line_t[lo:hi]), bool)
        mask = None
        if zone is not None:
            mask = self._line_column(self.lines.zone)[lo:hi] == int(zone)
        if kind is not None:
            is_kind = (self._line_column(self.lines.stream)[lo:hi] == _TRACEBACK) == (kind == "error")
            mask = is_kind if mask is None else mask & is_kind
        return mask

    def _other_mask(self, zone: int | None, kind: str | None, lo: int = 0, hi: int | None = None) -> np.ndarray:
        mask = np.ones(len(self._other_t[lo:hi]), bool)
        if zone is not None:
            mask &= self._other_zone[lo:hi] == int(zone)
        if kind is not None:
            mask &= self._other_kind[lo:hi] == KINDS.index(kind)
        return mask

    def _marks_of(self, zone: int | None, kind: str | None) -> tuple[np.ndarray, ...]:
        """(times, zones, kinds, sources, indices) of the marks of `zone` and `kind` in time order."""
        mask = self._line_mask(zone, kind)
        lines = np.arange(len(self._line_t), dtype=np.int32)
        line_idx = lines if self._line_order is None else self._line_order.astype(np.int32)
        columns = [self._line_t, self._line_column(self.lines.zone).astype(np.int8, copy=False), self._line_kinds(),
                   np.full(len(lines), _SRC_LOG, np.int8), line_idx]
        if mask is not None:
            columns = [column[mask] for column in columns]
        other = self._other_mask(zone, kind)
        others = [a[other] for a in (self._other_t, self._other_zone, self._other_kind, self._other_src,
                                     self._other_idx)]
        at = np.searchsorted(columns[0], others[0], "right")
        return tuple(_spliced(np.asarray(a, b.dtype), at, b) for a, b in zip(columns, others))

    def _mark_times(self, zone: int | None, kind: str | None) -> np.ndarray:
        """The distinct times of the marks of `zone` (-1: the match's own) and `kind`, ascending."""
        key = (zone, kind)
        times = self._mark_cache.get(key)
        if times is None:
            lines = self._line_times(zone, kind)
            others = self._other_t[self._other_mask(zone, kind)]
            times = _distinct(np.sort(np.concatenate([lines, others]), kind="stable")) if len(others) else lines
            self._mark_cache[key] = times
        return times

    def _line_times(self, zone: int | None, kind: str | None) -> np.ndarray:
        """The distinct times of the lines of `zone` (None: all) that are marks of `kind`; one
        array for a robot's prints and all its lines when it printed no traceback (kept once made)."""
        if kind in ("see", "score") or zone == -1:
            return self._line_t[:0]
        if kind is not None and not self._has_traceback(zone):
            if kind == "error":
                return self._line_t[:0]
            kind = None
        key = (zone, kind)
        times = self._line_time_cache.get(key)
        if times is None:
            rows = self._zone_rows(zone) if zone is not None else None
            times = self._line_t if rows is None else self._line_t[rows]
            if kind is not None:
                stream = self._line_column(self.lines.stream)
                stream = stream if rows is None else stream[rows]
                times = times[(stream == _TRACEBACK) == (kind == "error")]
            times = self._line_time_cache[key] = _distinct(times)
        return times

    def _has_traceback(self, zone: int | None) -> bool:
        """Whether robot `zone` (None: any) printed a traceback line."""
        if zone not in self._traceback_cache:
            rows = self._zone_rows(zone) if zone is not None else None
            stream = self._line_column(self.lines.stream)
            stream = stream if rows is None else stream[rows]
            self._traceback_cache[zone] = bool((stream == _TRACEBACK).any())
        return self._traceback_cache[zone]

    def next_mark(self, t_ns: int, zone: int | None = None, kind: str | None = None) -> int | None:
        """The time of the first event strictly after t, for robot `zone` (None: all) and of
        `kind` (None: any of KINDS); None if there is none."""
        times = self._mark_times(zone, kind)
        k = int(np.searchsorted(times, int(t_ns), "right"))
        return int(times[k]) if k < len(times) else None

    def prev_mark(self, t_ns: int, zone: int | None = None, kind: str | None = None) -> int | None:
        """The time of the last event strictly before t (same filters as next_mark)."""
        times = self._mark_times(zone, kind)
        k = int(np.searchsorted(times, int(t_ns), "left")) - 1
        return int(times[k]) if k >= 0 else None

    def _zone_rows(self, zone: int) -> np.ndarray:
        """The positions, in the lines' time order, of robot `zone`'s lines (kept once made)."""
        rows = self._zone_row_cache.get(zone)
        if rows is None:
            rows = self._zone_row_cache[zone] = np.flatnonzero(self._line_column(self.lines.zone) == zone)
        return rows

    def mark_times(self, zone: int | None = None, kind: str | None = None) -> np.ndarray:
        """The distinct times of the timeline marks of robot `zone` (-1: the match's own marks;
        None: all) and `kind` (None: any), ascending (read-only: it is shared)."""
        return self._mark_times(zone, kind)

    def mark_arrays(self, zone: int | None = None, kind: str | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times, zones (-1: the match's own), kinds (indices into KINDS)) of every timeline mark
        in time order, filtered as next_mark filters them."""
        t, z, k, _, _ = self._marks_of(zone, kind)
        return t, z, k

    def marks_at(self, t_ns: int, zone: int | None = None, kind: str | None = None) -> list[Mark]:
        """The events at exactly t (same filters as next_mark), described."""
        t_ns = int(t_ns)
        lo, hi = int(np.searchsorted(self._line_t, t_ns, "left")), int(np.searchsorted(self._line_t, t_ns, "right"))
        mask = self._line_mask(zone, kind, lo, hi)
        rows = np.arange(lo, hi) if mask is None else lo + np.flatnonzero(mask)
        kinds = self._line_kinds_at(rows)
        out = [self._describe(t_ns, _SRC_LOG, int(i), int(k))
               for i, k in zip(self._line_column_at(rows).tolist(), kinds.tolist())]
        lo = int(np.searchsorted(self._other_t, t_ns, "left"))
        hi = int(np.searchsorted(self._other_t, t_ns, "right"))
        for j in (lo + np.flatnonzero(self._other_mask(zone, kind, lo, hi))).tolist():
            out.append(self._describe(t_ns, int(self._other_src[j]), int(self._other_idx[j]), int(self._other_kind[j]),
                                      int(self._other_zone[j])))
        return out

    def _line_column_at(self, rows: np.ndarray) -> np.ndarray:
        """The line numbers at positions `rows` of the lines' time order."""
        return rows if self._line_order is None else self._line_order[rows]

    def _line_kinds_at(self, rows: np.ndarray) -> np.ndarray:
        stream = self.lines.stream[self._line_column_at(rows)]
        return np.where(stream == _TRACEBACK, KINDS.index("error"), KINDS.index("print"))

    def marks(self) -> list[Mark]:
        """Every event on the timeline, described, in time order."""
        t, z, k, src, idx = self._marks_of(None, None)
        return [self._describe(*row) for row in zip(t.tolist(), src.tolist(), idx.tolist(), k.tolist(), z.tolist())]

    def _describe(self, t: int, src: int, i: int, k: int, z: int | None = None) -> Mark:
        """The mark of source `src` (a line, event, see() or score sample) number i at t, of kind
        index k, for zone z (a line's own zone if None)."""
        kind = KINDS[k]
        if src == _SRC_LOG:
            line: LogLine = self.lines[i]
            z = int(self.lines.zone[i])
            where = _where(line.file, line.line)
            text = f"robot {z} {'printed' if line.stream != Stream.TRACEBACK else 'traceback'}: " \
                   f"{_short(line.text)}" + (f" ({where})" if where else "")
        elif src == _SRC_EVENT:
            e = self.log.events[i]
            if e.kind == EventKind.CRASHED:
                text = f"robot {z} crashed: {_error_detail(e.error)}"
            else:
                text = f"recording aborted: {_short(e.data.get('message', ''))}"
        elif src == _SRC_SEE:
            rec = self.sees[i]
            seen = [str(m["code"]) for m in rec.seen]
            text = f"robot {z} see(): {len(seen)} marker{'s' if len(seen) != 1 else ''}" + \
                   (f" ({', '.join(seen)})" if seen else "") + \
                   (f", {len(rec.rejected)} rejected" if rec.rejected else "")
        else:
            text = self._score_event_at[(t, z)].text
        return Mark(t, None if z < 0 else z, kind, text)

    # -- notices -----------------------------------------------------------------------------

    def notices(self, cut_off: bool = True) -> list[str]:
        """Plain-text notices about the file as a whole (cut off, aborted, interrupted...);
        cut_off=False leaves out the cut-off notice (a file still being recorded)."""
        out = []
        log = self.log
        if log.truncated and cut_off:
            out.append(f"This match file is cut off: it shows the match up to {log.recorded_until:g} s "
                       f"(of {self.duration:g} s), its last complete second.")
        result = self.final
        if result is not None and result.status == Status.ABORTED:
            abort = result.abort
            where = _where(abort.file, abort.line) if abort is not None else ""
            out.append(f"The recording was aborted at {result.recorded_until:g} s: "
                       f"{abort.message if abort is not None else ''}" + (f" ({where})" if where else ""))
        elif result is not None and result.status == Status.INTERRUPTED:
            out.append(f"The recording was interrupted at {result.recorded_until:g} s.")
        # A warning that several robots got (the same line of the same program) is said once.
        said: dict[tuple, list] = {}
        for e in self.warnings:
            key = (str(e.data.get("message", "")), _where(e.data.get("file"), e.data.get("line")))
            said.setdefault(key, [])
            if e.zone is not None and e.zone not in said[key]:
                said[key].append(e.zone)
        for (message, where), zones in said.items():
            source = ", ".join(x for x in (_robots(sorted(zones)) if zones else "", where) if x)
            out.append(f"Warning ({source}): {message}" if source else f"Warning: {message}")
        return out
