"""The records that cross the layers: what the engine writes, the match file holds, and the
reader, summary, viewer and command line show. Each is spelled here once.

Every record is a frozen dataclass (or, for the two kinds of time-series sample, a NamedTuple)
with `to_json()`, the JSON object exactly as the match file holds it, and `from_json(obj)`, which
checks the documented shape and raises ValueError if the object does not have it: a reader then
skips that record (or refuses the file, for the inputs and the scene), so that everything
downstream may rely on the types. The str enums give the spellings of the words in the file.

Adding a field to a record is one change here (its attribute, `to_json`, `from_json`) plus the
code that fills it and the code that shows it. Imports nothing of the engine or the viewer.
"""

from __future__ import annotations

import base64
import binascii
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any, NamedTuple

from .units import MAX_MATCH_SECONDS, NS, TEAMS

# -- the words -------------------------------------------------------------------------------------


class Status(StrEnum):
    """How a recording ended."""

    COMPLETE = "complete"
    INTERRUPTED = "interrupted"       # Ctrl-C: the file holds the match up to then
    ABORTED = "aborted"               # the wall-clock backstop, or the simulation process died


class RobotStatus(StrEnum):
    """How a robot's program stood when the match ended (SPEC 8)."""

    RUNNING = "running"               # still running when the match ended
    FINISHED = "finished"             # returned, or called sys.exit() (see exit_code)
    CRASHED = "crashed"               # an uncaught exception, SyntaxError included (see error)


class BodyKind(StrEnum):
    """What a moving body is (its ident: a robot's zone, a token's code)."""

    ROBOT = "robot"
    TOKEN = "token"


class Stream(StrEnum):
    """Where a logged line came from."""

    STDOUT = "stdout"
    STDERR = "stderr"
    TRACEBACK = "traceback"


class EventKind(StrEnum):
    """The kinds of /robocon/events record (files may hold kinds a later version added)."""

    STARTED = "started"               # program: the program's path
    FINISHED = "finished"             # exit_code
    CRASHED = "crashed"               # error: an ErrorRecord
    MOTOR = "motor"                   # index (1 left, 2 right), value (percent)
    SERVO = "servo"                   # index (1-4), value (percent)
    GPIO_MODE = "gpio_mode"           # pin, mode ("OUTPUT", "INPUT", ...)
    GPIO_WRITE = "gpio_write"         # pin, value
    WAIT_START = "wait_start"         # the program waits for the start button
    MOTOR_POWER = "motor_power"       # on: the 12 V rail that powers the motors (R.stop() cuts it)
    STATUS_LED = "status_led"         # on: the status LED (R.wait_start_blink())
    WARNING = "warning"               # message (and file, line for a robot's)
    DROPPED = "dropped"               # lines: printed lines over the per-robot cap
    ABORTED = "aborted"               # file, line, message: the recording was aborted here
    EVENTS_DROPPED = "events_dropped"  # events, second: events over the per-robot cap in that second


class ScoredFor(StrEnum):
    """Why a breakdown item scored (SPEC 2)."""

    CONTROL = "control"               # touched by that team's robot
    ZONE = "zone"                     # fully in that team's zone
    LEFT_ZONE = "left zone"           # the team's robot left its own zone (code None)
    VOID = "void"                     # controlled by two or more robots: nothing (team None)


class ChangeReason(StrEnum):
    """Why a token's scoring (or a team's left-zone point) changed between two score samples."""

    ENTERED_ZONE = "entered zone"     # the token now lies fully in a zone (ScoreChange.zone)
    LEFT_ZONE = "left zone"           # it no longer lies fully in the zone it was in (was_zone)
    CONTROL_GAINED = "control gained" # a robot touches it that did not
    CONTROL_LOST = "control lost"     # a robot that touched it no longer does
    VOIDED = "voided"                 # two or more robots control it: it scores nothing
    LEFT_ZONE_POINT = "left-zone point"  # the team's robot has been entirely outside its zone (code None)


# foxglove.LogLevel of each stream on /log (INFO, WARNING, ERROR).
LOG_LEVELS = {Stream.STDOUT: 2, Stream.STDERR: 3, Stream.TRACEBACK: 4}
_STREAM_OF_LEVEL = {level: stream for stream, level in LOG_LEVELS.items()}


# -- shape checks ----------------------------------------------------------------------------------


def is_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def is_num(x: Any) -> bool:
    """A finite JSON number (bools are not numbers)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _opt(x: Any, test) -> bool:
    return x is None or test(x)


# Ranges every record's numbers keep to (SPEC 7): a file that says otherwise is damaged or
# crafted, and a number out of them (2**70 points, a zone of -5, a line 10**30) would overflow an
# array or an index further on.
SMALL = 1 << 31            # counts, points, line numbers, exit codes, pixels: |x| < 2**31
MAX_NS = (1 << 63) - 1     # a time in nanoseconds fits int64
MAX_METRES = 1000.0        # any length or coordinate in the arena


def is_small(x: Any) -> bool:
    """An integer with |x| < 2**31."""
    return is_int(x) and -SMALL < x < SMALL


def is_zone(x: Any) -> bool:
    """A zone (== team) number: 0-3."""
    return is_int(x) and x in TEAMS


def is_ns(x: Any) -> bool:
    """A time in nanoseconds: 0 <= t < 2**63."""
    return is_int(x) and 0 <= x <= MAX_NS


def is_metres(x: Any) -> bool:
    """A finite length or coordinate within the arena's scale."""
    return is_num(x) and abs(x) <= MAX_METRES


def _is_str(x: Any) -> bool:
    return isinstance(x, str)


def _require(ok: bool, what: str) -> None:
    if not ok:
        raise ValueError(what)


def _object(obj: Any, what: str) -> Mapping:
    _require(isinstance(obj, dict), f"{what} is not an object")
    return obj


def _nums(x: Any, n: int, test=None) -> bool:
    test = is_metres if test is None else test
    return isinstance(x, (list, tuple)) and len(x) == n and all(test(v) for v in x)


def stamp(t_ns: int) -> dict:
    """A foxglove time {"sec", "nsec"}."""
    sec, nsec = divmod(int(t_ns), NS)
    return {"sec": sec, "nsec": nsec}


# -- the result ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ErrorRecord:
    """A program's crash (SPEC 8): exception type and message, the innermost line of the robot's
    own code (None if none), and the traceback text."""

    type: str
    message: str
    file: str | None
    line: int | None
    traceback: str

    def to_json(self) -> dict:
        return {"type": self.type, "message": self.message, "file": self.file, "line": self.line,
                "traceback": self.traceback}

    @classmethod
    def from_json(cls, obj: Any) -> ErrorRecord:
        _require(isinstance(obj, dict) and all(k in obj for k in ("type", "message", "file", "line", "traceback"))
                 and _is_str(obj["type"]) and _is_str(obj["message"]) and _opt(obj["file"], _is_str)
                 and _opt(obj["line"], is_small) and _is_str(obj["traceback"]), "malformed error record")
        return cls(obj["type"], obj["message"], obj["file"], obj["line"], obj["traceback"])


@dataclass(frozen=True)
class RobotOutcome:
    """How one robot ended: its zone, its program (the path as given), status, and the exit code
    (finished) or the error (crashed)."""

    zone: int
    program: str | None
    status: RobotStatus = RobotStatus.RUNNING
    exit_code: int | None = None
    error: ErrorRecord | None = None

    def to_json(self) -> dict:
        return {"zone": self.zone, "program": self.program, "status": self.status,
                "exit_code": self.exit_code, "error": None if self.error is None else self.error.to_json()}

    @classmethod
    def from_json(cls, obj: Any) -> RobotOutcome:
        _require(isinstance(obj, dict) and is_zone(obj.get("zone")) and "program" in obj
                 and _opt(obj["program"], _is_str)
                 and obj.get("status", RobotStatus.RUNNING) in tuple(RobotStatus)
                 and _opt(obj.get("exit_code"), is_small), "malformed robot entry")
        error = obj.get("error")
        return cls(obj["zone"], obj["program"], RobotStatus(obj.get("status", RobotStatus.RUNNING)),
                   obj.get("exit_code"), None if error is None else ErrorRecord.from_json(error))

    def summary(self) -> dict:
        """The robot as SPEC 8's summary shows it: exit_code only when it finished."""
        out = {"zone": self.zone, "program": self.program, "status": self.status,
               "error": None if self.error is None else self.error.to_json()}
        if self.status == RobotStatus.FINISHED:
            out["exit_code"] = self.exit_code
        return out


@dataclass(frozen=True)
class BreakdownItem:
    """One line of the final breakdown: token `code` (None for a robot leaving its zone) scored
    `points` for `team` (None when void), by `kind` (on disk: "for")."""

    code: int | None
    team: int | None
    points: int
    kind: str  # a ScoredFor

    def to_json(self) -> dict:
        return {"code": self.code, "team": self.team, "points": self.points, "for": self.kind}

    @classmethod
    def from_json(cls, obj: Any) -> BreakdownItem:
        _require(isinstance(obj, dict) and "code" in obj and "team" in obj and _opt(obj["code"], is_small)
                 and _opt(obj["team"], is_zone) and is_small(obj.get("points")) and _is_str(obj.get("for")),
                 "malformed breakdown item")
        kind = obj["for"]
        return cls(obj["code"], obj["team"], obj["points"], ScoredFor(kind) if kind in tuple(ScoredFor) else kind)


def _item(obj: Any) -> BreakdownItem | None:
    return None if obj is None else BreakdownItem.from_json(obj)


def _teams(x: Any) -> bool:
    return isinstance(x, list) and len(x) <= len(TEAMS) and all(is_zone(v) for v in x)


@dataclass(frozen=True)
class ScoreChange:
    """Why the score changed at a score sample (/robocon/score_change): token `code` (None for a
    team's left-zone point) scored `before` at the previous sample and `after` at this one
    (None: nothing), because of `why` (ChangeReasons); `zone` and `by` say where the token is now
    (the zone it lies fully in, the teams whose robots control it), `was_zone` and `was_by`
    where it was. Written by the engine with every score sample whose breakdown changed."""

    t_ns: int
    code: int | None
    before: BreakdownItem | None
    after: BreakdownItem | None
    why: tuple[str, ...] = ()
    zone: int | None = None
    was_zone: int | None = None
    by: tuple[int, ...] = ()
    was_by: tuple[int, ...] = ()

    def deltas(self) -> dict[int, int]:
        """team -> points this change gave (negative: took) that team."""
        out: dict[int, int] = {}
        for item, sign in ((self.before, -1), (self.after, 1)):
            if item is not None and item.team is not None and item.points:
                out[item.team] = out.get(item.team, 0) + sign * item.points
        return {team: d for team, d in out.items() if d}

    def to_json(self) -> dict:
        return {"code": self.code, "before": None if self.before is None else self.before.to_json(),
                "after": None if self.after is None else self.after.to_json(), "why": list(self.why),
                "zone": self.zone, "was_zone": self.was_zone, "by": list(self.by), "was_by": list(self.was_by)}

    @classmethod
    def from_json(cls, t_ns: int, obj: Any) -> ScoreChange:
        _require(isinstance(obj, dict) and "code" in obj and _opt(obj["code"], is_small)
                 and _opt(obj.get("zone"), is_zone) and _opt(obj.get("was_zone"), is_zone)
                 and isinstance(obj.get("why", []), list) and all(_is_str(w) for w in obj.get("why", []))
                 and _teams(obj.get("by", [])) and _teams(obj.get("was_by", [])), "malformed score change")
        why = tuple(ChangeReason(w) if w in tuple(ChangeReason) else w for w in obj.get("why", []))
        return cls(t_ns, obj["code"], _item(obj.get("before")), _item(obj.get("after")), why, obj.get("zone"),
                   obj.get("was_zone"), tuple(obj.get("by", [])), tuple(obj.get("was_by", [])))


@dataclass(frozen=True)
class Abort:
    """Why a recording was aborted: the robot (None: the simulator itself), its file:line if
    known, and a one-line message."""

    zone: int | None
    file: str | None
    line: int | None
    message: str

    def to_json(self) -> dict:
        return {"zone": self.zone, "file": self.file, "line": self.line, "message": self.message}

    @classmethod
    def from_json(cls, obj: Any) -> Abort:
        _require(isinstance(obj, dict) and _opt(obj.get("zone"), is_zone) and _opt(obj.get("file"), _is_str)
                 and _opt(obj.get("line"), is_small) and _is_str(obj.get("message", "")), "malformed abort")
        return cls(obj.get("zone"), obj.get("file"), obj.get("line"), obj.get("message", ""))


@dataclass(frozen=True)
class Result:
    """The final result of a match file (/robocon/result): how and when the recording ended, the
    match length and seed, every team's score, the breakdown and how each robot ended."""

    status: Status
    recorded_until: float                 # seconds
    scores: Mapping[int, int]             # team -> points
    breakdown: tuple[BreakdownItem, ...] = ()
    robots: tuple[RobotOutcome, ...] = ()
    abort: Abort | None = None
    duration: float | None = None         # seconds asked for (files of early versions lack it)
    seed: int | None = None

    def to_json(self) -> dict:
        out = {"status": self.status, "recorded_until": self.recorded_until}
        if self.duration is not None:
            out["duration"] = self.duration
        if self.seed is not None:
            out["seed"] = self.seed
        out.update(scores={str(k): v for k, v in self.scores.items()},
                   breakdown=[b.to_json() for b in self.breakdown],
                   robots=[r.to_json() for r in self.robots],
                   abort=None if self.abort is None else self.abort.to_json())
        return out

    @classmethod
    def from_json(cls, obj: Any) -> Result:
        _require(isinstance(obj, dict) and obj.get("status") in tuple(Status)
                 and is_num(obj.get("recorded_until")) and 0 <= obj["recorded_until"] <= MAX_NS / NS, "malformed result")
        scores = obj.get("scores")
        _require(isinstance(scores, dict) and len(scores) <= len(TEAMS) and all(is_small(v) for v in scores.values()),
                 "malformed scores")
        by_team = {int(k): v for k, v in scores.items()}  # ValueError for a key that is no number
        breakdown, robots = obj.get("breakdown"), obj.get("robots")
        _require(isinstance(breakdown, list) and isinstance(robots, list), "malformed result")
        _require(_opt(obj.get("duration"), lambda d: is_num(d) and 0 < d <= MAX_MATCH_SECONDS), "malformed duration")
        _require(_opt(obj.get("seed"), is_int), "malformed seed")
        abort = obj.get("abort")
        _require(abort is None or isinstance(abort, dict), "malformed abort")
        return cls(Status(obj["status"]), obj["recorded_until"], by_team,
                   tuple(BreakdownItem.from_json(b) for b in breakdown),
                   tuple(RobotOutcome.from_json(r) for r in robots),
                   None if abort is None else Abort.from_json(abort), obj.get("duration"), obj.get("seed"))

    def all_scores(self) -> dict[int, int]:
        """Every team's points, 0 for a team the result does not name."""
        return {team: int(self.scores.get(team, 0)) for team in TEAMS}


@dataclass(frozen=True)
class Recording:
    """How a recording ended: where its file is, and the result written into it."""

    path: Path
    result: Result


@dataclass(frozen=True)
class DataFile:
    """A data file (its bytes) or a folder (its names) of a program's folder, as the program first
    found it (/robocon/file; on disk the bytes are base64); the path is relative to the match
    file."""

    zone: int | None
    path: str
    value: bytes | list[str]

    def to_json(self) -> dict:
        if isinstance(self.value, (bytes, bytearray)):
            fields = {"data": base64.b64encode(bytes(self.value)).decode("ascii")}
        else:
            fields = {"names": [str(name) for name in self.value]}
        return {"zone": self.zone, "path": self.path, **fields}

    @classmethod
    def from_json(cls, obj: Any) -> DataFile:
        _require(_is_str(obj["path"]) and _opt(obj.get("zone"), is_zone), "malformed file record")
        if "data" in obj:
            _require(_is_str(obj["data"]), "malformed file record")
            try:
                value = base64.b64decode(obj["data"].encode("ascii"), validate=True)
            except binascii.Error as exc:
                raise ValueError(f"file data is not base64: {exc}") from None
        else:
            _require(isinstance(obj["names"], list) and all(_is_str(n) for n in obj["names"]),
                     "malformed folder record")
            value = list(obj["names"])
        return cls(obj.get("zone"), obj["path"], value)


# -- the scene -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Body:
    """A moving body: a robot (ident = its zone) or a token (ident = its code); a box of `length`
    along its heading by `width` by `height`. Its index in Scene.bodies is its pose index."""

    kind: str  # a BodyKind
    ident: int
    length: float
    width: float
    height: float

    @property
    def frame(self) -> str:
        """Frame and entity name: "robot<zone>" or "token<code>"."""
        return f"{self.kind}{self.ident}"

    def to_json(self) -> dict:
        return {"kind": self.kind, "ident": self.ident, "length": self.length, "width": self.width,
                "height": self.height}

    @classmethod
    def from_json(cls, obj: Any) -> Body:
        _require(isinstance(obj, dict) and _is_str(obj.get("kind")) and is_small(obj.get("ident"))
                 and all(is_metres(obj.get(k)) and obj[k] >= 0 for k in ("length", "width", "height")),
                 "malformed body")
        kind = obj["kind"]
        return cls(BodyKind(kind) if kind in tuple(BodyKind) else kind, obj["ident"], obj["length"], obj["width"],
                   obj["height"])


@dataclass(frozen=True)
class Zone:
    """A team's zone: its floor rectangle (xmin, ymin, xmax, ymax) and its colour's name."""

    zone: int
    rect: tuple[float, float, float, float]
    colour: str

    def to_json(self) -> dict:
        return {"zone": self.zone, "rect": list(self.rect), "colour": self.colour}

    @classmethod
    def from_json(cls, obj: Any) -> Zone:
        _require(isinstance(obj, dict) and is_zone(obj.get("zone")) and _nums(obj.get("rect"), 4)
                 and _is_str(obj.get("colour", "")), "malformed zone")
        return cls(obj["zone"], tuple(obj["rect"]), obj.get("colour", ""))


@dataclass(frozen=True)
class WallMarker:
    """An arena marker: its code, the centre of its face, the unit normal into the arena and its
    side with the white border (metres)."""

    code: int
    centre: tuple[float, float, float]
    normal: tuple[float, float]
    size: float

    def to_json(self) -> dict:
        return {"code": self.code, "centre": list(self.centre), "normal": list(self.normal), "size": self.size}

    @classmethod
    def from_json(cls, obj: Any) -> WallMarker:
        _require(isinstance(obj, dict) and is_small(obj.get("code")) and _nums(obj.get("centre"), 3)
                 and _nums(obj.get("normal"), 2) and is_metres(obj.get("size")) and obj["size"] > 0,
                 "malformed wall marker")
        return cls(obj["code"], tuple(obj["centre"]), tuple(obj["normal"]), obj["size"])


@dataclass(frozen=True)
class Arena:
    """The static arena: floor side, zones, wall markers and the token markers' side (metres)."""

    size: float
    zones: tuple[Zone, ...] = ()
    wall_markers: tuple[WallMarker, ...] = ()
    token_marker: float | None = None

    def to_json(self) -> dict:
        out = {"size": self.size, "zones": [z.to_json() for z in self.zones],
               "wall_markers": [m.to_json() for m in self.wall_markers]}
        if self.token_marker is not None:
            out["token_marker"] = self.token_marker
        return out

    @classmethod
    def from_json(cls, obj: Any) -> Arena:
        _object(obj, "arena")
        _require(is_metres(obj.get("size")) and obj["size"] > 0, "the arena has no size")
        zones, markers = obj.get("zones", []), obj.get("wall_markers", [])
        _require(isinstance(zones, list) and isinstance(markers, list), "malformed arena")
        _require(_opt(obj.get("token_marker"), lambda m: is_metres(m) and m >= 0), "malformed token_marker")
        _require(len(zones) <= len(TEAMS), "more zones than teams")
        return cls(obj["size"], tuple(Zone.from_json(z) for z in zones),
                   tuple(WallMarker.from_json(m) for m in markers), obj.get("token_marker"))


@dataclass(frozen=True)
class CameraMount:
    """Where a robot's camera sits: metres above the floor and ahead of the robot's centre, and
    its pitch in degrees (positive up)."""

    height: float
    forward: float
    pitch: float

    def to_json(self) -> dict:
        return {"height": self.height, "forward": self.forward, "pitch": self.pitch}

    @classmethod
    def from_json(cls, obj: Any) -> CameraMount:
        _require(isinstance(obj, dict) and all(is_metres(obj.get(k)) for k in ("height", "forward"))
                 and is_num(obj.get("pitch")) and abs(obj["pitch"]) <= 360, "malformed camera")
        return cls(obj["height"], obj["forward"], obj["pitch"])


@dataclass(frozen=True)
class SceneRobot:
    """A robot in the match: its zone, its program's path and its camera (None in files of early
    versions)."""

    zone: int
    program: str | None
    camera: CameraMount | None = None

    def to_json(self) -> dict:
        out = {"zone": self.zone, "program": self.program}
        if self.camera is not None:
            out["camera"] = self.camera.to_json()
        return out

    @classmethod
    def from_json(cls, obj: Any) -> SceneRobot:
        _require(isinstance(obj, dict) and is_zone(obj.get("zone")) and "program" in obj
                 and _opt(obj["program"], _is_str), "malformed robot")
        camera = obj.get("camera")
        return cls(obj["zone"], obj["program"], None if camera is None else CameraMount.from_json(camera))


MAX_BODIES = 1024  # no match has more than a few dozen bodies; a scene naming more is damaged
MAX_PIXELS = 1 << 14  # an image side: the 2019 camera's largest is 1920


@dataclass(frozen=True)
class Scene:
    """/robocon/scene: the static arena, the moving bodies (their order is the pose index order)
    and the robots in the match."""

    arena: Arena
    bodies: tuple[Body, ...]
    robots: tuple[SceneRobot, ...] = ()

    def robot(self, zone: int) -> SceneRobot | None:
        return next((r for r in self.robots if r.zone == zone), None)

    def to_json(self) -> dict:
        return {"arena": self.arena.to_json(), "bodies": [b.to_json() for b in self.bodies],
                "robots": [r.to_json() for r in self.robots]}

    @classmethod
    def from_json(cls, obj: Any) -> Scene:
        _require(isinstance(obj, dict) and isinstance(obj.get("bodies"), list), "no body list")
        _require(len(obj["bodies"]) <= MAX_BODIES, f"{len(obj['bodies'])} bodies, more than any match has")
        robots = obj.get("robots", [])
        _require(isinstance(robots, list), "robots is not a list")
        _require(len(robots) <= len(TEAMS), f"{len(robots)} robots; an arena has {len(TEAMS)} zones")
        return cls(Arena.from_json(obj.get("arena")), tuple(Body.from_json(b) for b in obj["bodies"]),
                   tuple(SceneRobot.from_json(r) for r in robots))


# -- what happens during the match -----------------------------------------------------------------


_ROBOT_NAMES = {f"{BodyKind.ROBOT}{zone}": zone for zone in TEAMS}   # a log line's name: "robot0"..."robot3"


@dataclass(frozen=True)
class LogLine:
    """A line a robot printed (or its traceback), with the file:line of its code that printed it;
    on disk a foxglove.Log on /log."""

    t_ns: int
    zone: int
    stream: str  # a Stream
    text: str
    file: str | None
    line: int | None

    def to_json(self) -> dict:
        level = LOG_LEVELS.get(self.stream)
        if level is None:
            raise ValueError(f"unknown log stream {self.stream!r}; expected one of {sorted(map(str, LOG_LEVELS))}")
        return {"timestamp": stamp(self.t_ns), "level": level, "message": self.text,
                "name": f"{BodyKind.ROBOT}{int(self.zone)}", "file": self.file or "",
                "line": int(self.line) if self.line else 0}

    @classmethod
    def from_json(cls, t_ns: int, obj: Any) -> LogLine:
        name, level = obj["name"], obj["level"]
        _require(_is_str(name) and name in _ROBOT_NAMES and is_int(level) and 0 <= level <= 5
                 and _is_str(obj["message"]) and _is_str(obj["file"]) and is_small(obj["line"]) and obj["line"] >= 0,
                 "malformed log line")
        return cls(t_ns, _ROBOT_NAMES[name], _STREAM_OF_LEVEL.get(level, Stream.STDOUT), obj["message"],
                   obj["file"] or None, obj["line"] or None)


@dataclass(frozen=True)
class Event:
    """A robot's lifecycle or actuator event (zone None: the match's own); `data` holds the
    fields of its kind (see EventKind)."""

    t_ns: int
    zone: int | None
    kind: str  # an EventKind
    data: Mapping[str, Any] = field(default_factory=dict)

    @property
    def error(self) -> ErrorRecord | None:
        """A crashed event's error."""
        error = self.data.get("error")
        return ErrorRecord.from_json(error) if self.kind == EventKind.CRASHED and error is not None else None

    def to_json(self) -> dict:
        return {**self.data, "zone": self.zone, "kind": self.kind}

    @classmethod
    def from_json(cls, t_ns: int, obj: Any) -> Event:
        _require(isinstance(obj, dict) and _opt(obj["zone"], is_zone) and _is_str(obj["kind"]), "malformed event")
        kind = obj["kind"]
        if kind == EventKind.CRASHED:
            ErrorRecord.from_json(obj.get("error"))
        elif kind == EventKind.FINISHED:
            _require(_opt(obj.get("exit_code"), is_small), "malformed exit code")
        elif kind == EventKind.DROPPED:
            _require(_opt(obj.get("lines"), is_small), "malformed dropped count")
        elif kind == EventKind.EVENTS_DROPPED:
            _require(_opt(obj.get("events"), is_small) and _opt(obj.get("second"), is_small),
                     "malformed dropped events count")
        elif kind in (EventKind.WARNING, EventKind.ABORTED):
            _require(_opt(obj.get("message"), _is_str) and _opt(obj.get("file"), _is_str)
                     and _opt(obj.get("line"), is_small), "malformed warning")
        elif kind == EventKind.STARTED:
            _require(_opt(obj.get("program"), _is_str), "malformed program")
        data = {k: v for k, v in obj.items() if k not in ("zone", "kind")}
        return cls(t_ns, obj["zone"], EventKind(kind) if kind in tuple(EventKind) else kind, data)


class ScoreSample(NamedTuple):
    """The live score at a moment (every 0.25 s): team -> points."""

    t_ns: int
    scores: Mapping[int, int]

    def to_json(self) -> dict:
        return {"scores": {str(int(k)): int(v) for k, v in self.scores.items()}}

    @classmethod
    def from_json(cls, t_ns: int, obj: Any) -> ScoreSample:
        _require(isinstance(obj["scores"], dict) and len(obj["scores"]) <= len(TEAMS)
                 and all(is_small(v) for v in obj["scores"].values()), "malformed score")
        return cls(t_ns, {int(k): v for k, v in obj["scores"].items()})


class StateHash(NamedTuple):
    """The SHA-256 of the simulation state at the end of one simulated second."""

    t_ns: int
    second: int
    sha256: str

    def to_json(self) -> dict:
        return {"second": int(self.second), "sha256": self.sha256}

    @classmethod
    def from_json(cls, t_ns: int, obj: Any) -> StateHash:
        _require(is_small(obj["second"]) and obj["second"] >= 0 and _is_str(obj["sha256"]), "malformed hash")
        return cls(t_ns, obj["second"], obj["sha256"])


@dataclass(frozen=True)
class SeeCamera:
    """The camera of one see() at capture: world position, heading (radians), pitch (degrees),
    and its intrinsics: focal lengths and image size in pixels."""

    position: tuple[float, float, float]
    heading: float
    pitch: float
    fx: float
    fy: float
    width: int
    height: int

    def to_json(self) -> dict:
        return {"position": list(self.position), "heading": self.heading, "pitch": self.pitch,
                "fx": self.fx, "fy": self.fy, "width": self.width, "height": self.height}

    @classmethod
    def from_json(cls, obj: Any) -> SeeCamera:
        _require(isinstance(obj, dict) and _nums(obj.get("position"), 3)
                 and all(is_num(obj.get(k)) and abs(obj[k]) < 1e6 for k in ("heading", "pitch", "fx", "fy"))
                 and obj["fx"] > 0 and obj["fy"] > 0
                 and all(is_int(obj.get(k)) and 0 < obj[k] <= MAX_PIXELS for k in ("width", "height")),
                 "malformed camera")
        return cls(tuple(obj["position"]), obj["heading"], obj["pitch"], obj["fx"], obj["fy"], obj["width"],
                   obj["height"])


def _marker_entry(obj: Any) -> dict:
    """A see() record's marker: code, body (pose index, None for a wall marker), face and world
    centre, plus what its list adds (seen: dist, rot_y, corners_px; rejected: reason and by or
    pixels)."""
    _require(isinstance(obj, dict) and is_small(obj.get("code")) and _opt(obj.get("body"), is_small)
             and "face" in obj and _nums(obj.get("world"), 3)
             and _opt(obj.get("reason"), _is_str) and _opt(obj.get("by"), is_small)
             and _opt(obj.get("pixels"), lambda x: is_num(x) and abs(x) < SMALL), "malformed marker entry")
    return obj


@dataclass(frozen=True)
class SeeRecord:
    """One R.see() (/robocon/see): the robot, when it captured and when the call returned, the
    resolution, the camera, the markers returned and every other marker facing the camera within
    its field of view with the reason it was not returned."""

    zone: int
    t_capture: int                    # ns
    t_return: int                     # ns
    res: tuple[int, int]
    camera: SeeCamera
    seen: tuple[dict, ...] = ()
    rejected: tuple[dict, ...] = ()

    def to_json(self) -> dict:
        return {"zone": self.zone, "t_capture": self.t_capture, "t_return": self.t_return, "res": list(self.res),
                "camera": self.camera.to_json(), "seen": list(self.seen), "rejected": list(self.rejected)}

    @classmethod
    def from_json(cls, obj: Any) -> SeeRecord:
        _require(isinstance(obj, dict) and is_zone(obj.get("zone")) and is_ns(obj.get("t_capture"))
                 and is_ns(obj.get("t_return")) and isinstance(obj.get("res"), list) and len(obj["res"]) == 2
                 and all(is_int(v) and 0 < v <= MAX_PIXELS for v in obj["res"]) and isinstance(obj.get("seen"), list)
                 and isinstance(obj.get("rejected"), list), "malformed see record")
        return cls(obj["zone"], obj["t_capture"], obj["t_return"], tuple(obj["res"]), SeeCamera.from_json(obj["camera"]),
                   tuple(_marker_entry(m) for m in obj["seen"]), tuple(_marker_entry(m) for m in obj["rejected"]))
