"""Match, arena and robot configuration: TOML loading, validation and the resolved config (SPEC 5).

The built-in files `robocon/configs/goldrush.toml` (arena) and `robocon/configs/minibot.toml` (robot)
are the defaults: every load reads them as the base layer and overlays the user's files on top.
The schema below holds only types, allowed ranges and descriptions; the match-level keys (seed,
duration, mode, [cpu]) have no built-in file, so their defaults live in the schema.

Every problem is reported as one `ConfigError` line naming the file as the user gave it, where in it,
what is wrong and what is allowed. Nothing is clamped.
"""

from __future__ import annotations

import dataclasses
import datetime
import difflib
import importlib.resources
import json
import math
import os
import pathlib
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robocon.engine.arena import box_corners, zone_frame_rect
from robocon.formats.errors import RoboconError
from robocon.formats.units import MATCH_SECONDS, TEAMS, TOKEN_CODES, TOKEN_CODES_TEXT

# --------------------------------------------------------------------------------------------------
# The resolved configuration (plain frozen dataclasses shared with the rest of the engine)


@dataclass(frozen=True)
class Start:
    """Start pose in the zone's frame: metres into the arena, metres along the wall (left +), degrees;
    and how far off it a robot put down by hand may be (+- metres in x and y, +- degrees)."""

    x: float
    y: float
    heading: float
    jitter_xy: float = 0.0
    jitter_heading: float = 0.0


@dataclass(frozen=True)
class BodySize:
    """Robot body box: width across the axle, length along the heading, height (metres); mass (kg)."""

    width: float
    length: float
    height: float
    mass: float


@dataclass(frozen=True)
class Drive:
    """Differential drive: wheel separation (m), speed at 100 % (m/s), max fractional motor offset."""

    axle: float
    base_speed: float
    motor_noise: float


@dataclass(frozen=True)
class Camera:
    """Camera mount and detector model (SPEC 4); fov None means the Pi camera's focal lengths.

    assumed_marker_width: the black-body width (metres) the library tells libkoki every marker
    has (0.1 in 2019), or "true" for each marker's real width; corner_noise: pixels (standard
    deviation) of the wobble of every corner in the picture. Their defaults here give an exact
    camera; a robot config's defaults (minibot.toml) are the 2019 robot's.
    """

    height: float
    forward: float
    pitch: float
    fov: float | None
    min_pixels: float
    pixel_noise: float
    motion_blur: bool
    latency: float
    assumed_marker_width: float | str = "true"
    corner_noise: float = 0.0


@dataclass(frozen=True)
class Pin:
    """What a GPIO input pin reads: the digital level something drives it to (None: nothing is
    connected, so INPUT reads False and INPUT_PULLUP True), and analog volts."""

    digital: bool | None
    analog: float


@dataclass(frozen=True)
class RobotConfig:
    """One robot's resolved configuration; gpio holds pins 1..4 in order."""

    start: Start
    body: BodySize
    drive: Drive
    camera: Camera
    gpio: tuple[Pin, Pin, Pin, Pin]
    python: int | str = "auto"   # 2, 3 or "auto": how its program is read (SPEC 3, "Python 2 programs")


@dataclass(frozen=True)
class TokenPlacement:
    """A token's initial position (metres, arena frame) and heading (degrees)."""

    code: int
    x: float
    y: float
    heading: float


@dataclass(frozen=True)
class ArenaConfig:
    """Arena geometry (metres, kg) and the initial token layout."""

    size: float
    token_size: float
    token_mass: float
    token_marker: float
    wall_marker: float
    wall_marker_bottom: float
    zone_width: float
    zone_depth: float
    tokens: tuple[TokenPlacement, ...]


@dataclass(frozen=True)
class CpuCosts:
    """Simulated microseconds charged per loop iteration/call, clock read, print, API call, sleep."""

    loop: float
    clock: float
    print: float
    api: float
    sleep: float


@dataclass(frozen=True)
class RobotEntry:
    """A robot in a match.

    program: the path as the match file / command line gave it (relative; this is what gets logged).
    program_path: base_dir / program, used only to read the file, never logged.
    """

    zone: int
    program: str
    program_path: pathlib.Path
    config: RobotConfig


@dataclass(frozen=True)
class MatchConfig:
    """A fully resolved match.

    robots are sorted by zone. base_dir is the folder relative paths are relative to (never logged).
    files holds (path relative to base_dir, TOML text) of every user config file read, for embedding.
    warnings holds one-line notes (e.g. a start pose outside its zone) that do not stop the match.
    """

    seed: int
    duration: float
    mode: str
    arena: ArenaConfig
    robots: tuple[RobotEntry, ...]
    cpu: CpuCosts
    base_dir: pathlib.Path
    files: tuple[tuple[str, str], ...]
    warnings: tuple[str, ...] = ()
    untrusted: bool = False   # robot code held to engine/untrusted.py (record --untrusted)


class ConfigError(RoboconError):
    """A bad configuration, as one line: '<file>: <where> <what is wrong>; <what is allowed>'.

    e.g. "match.toml: [[robots]] 2: zone: 5 is out of range; allowed: an integer 0-3"
    ([[robots]] and [[tokens]] tables are counted from 1, in file order).
    """


# --------------------------------------------------------------------------------------------------
# The schema, as data


_MISSING = object()
_INTERVAL = re.compile(r"^\s*([\[(])\s*([^,]+?)\s*,\s*([^,]+?)\s*([\])])\s*$")


@dataclass(frozen=True)
class Field:
    """A leaf key: its type, allowed values and meaning."""

    kind: type  # float, int, bool or str
    desc: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    choices: tuple[str, ...] = ()
    words: tuple[str, ...] = ()  # texts a number key also takes (e.g. "true")
    allowed: str = ""  # overrides the generated "allowed" text
    default: Any = _MISSING  # only for keys that no built-in file holds
    optional: bool = False  # may be absent (a row key with no default; None in the resolved config)
    nullable: bool = False  # may be null in from_dict data (JSON has null, TOML does not)
    values: tuple = ()  # the exact values allowed, for a key whose values differ in type (python)


def F(kind: type, rng: str = "", unit: str = "", desc: str = "", **kw: Any) -> Field:
    """Field shorthand; rng is an interval such as '(0, 2]' or '[32, 53]'."""
    if rng:
        m = _INTERVAL.match(rng)
        if m is None:
            raise ValueError(f"bad interval {rng!r}")
        lo, hi = (int(v) if kind is int else float(v) for v in (m.group(2), m.group(3)))
        kw.update(lo=lo, hi=hi, lo_open=m.group(1) == "(", hi_open=m.group(4) == ")")
    return Field(kind, desc, unit=unit, **kw)


@dataclass(frozen=True)
class Pins:
    """A table whose keys are the pin numbers, each a table of `item` keys."""

    keys: tuple[str, ...]
    item: dict


@dataclass(frozen=True)
class Rows:
    """An array of tables ([[name]]), each a table of `item` keys."""

    item: dict


ROBOT_SCHEMA: dict = {
    "python": F(object, desc="how the program is read: Python 2, Python 3, or whichever it is",
                values=(2, 3, "auto"), optional=True),
    "start": {
        "x": F(float, "[-100, 100]", "m", "metres into the arena from the zone's wall"),
        "y": F(float, "[-100, 100]", "m", "metres along the wall, left positive looking in"),
        "heading": F(float, "[-360, 360]", "degrees", "0 faces into the arena, anticlockwise +"),
        "jitter_xy": F(float, "[0, 1]", "m", "the start is off by up to this in x and y (seeded)"),
        "jitter_heading": F(float, "[0, 180]", "degrees", "the start heading is off by up to this (seeded)"),
    },
    "body": {
        "width": F(float, "(0, 2]", "m", "across the axle"),
        "length": F(float, "(0, 2]", "m", "along the heading"),
        "height": F(float, "(0, 2]", "m", "body height"),
        "mass": F(float, "(0, 100]", "kg", "robot mass"),
    },
    "drive": {
        "axle": F(float, "(0, 2]", "m", "distance between the wheels"),
        "base_speed": F(float, "(0, 10]", "m/s", "speed at 100 % power"),
        "motor_noise": F(float, "[0, 1)", "", "largest fixed fractional offset per motor"),
    },
    "camera": {
        "height": F(float, "(0, 3]", "m", "above the floor"),
        "forward": F(float, "[-2, 2]", "m", "ahead of the robot centre [body length / 2]"),
        "pitch": F(float, "(-90, 90)", "degrees", "positive tilts the camera up"),
        "fov": F(float, "(0, 180)", "degrees", "horizontal field of view override", optional=True,
               nullable=True),
        "min_pixels": F(float, "[0, 10000]", "pixels", "smallest detectable marker side"),
        "pixel_noise": F(float, "[0, 10000]", "pixels", "width of the random threshold offset"),
        "motion_blur": F(bool, desc="markers are missed while moving"),
        "latency": F(float, "[0, 60]", "s", "capture time at 640 px width"),
        "assumed_marker_width": F(float, "(0, 1]", "m", "the marker width the library assumes",
                                  words=("true",)),
        "corner_noise": F(float, "[0, 100]", "pixels", "standard deviation of each corner's wobble"),
    },
    "gpio": Pins(
        ("1", "2", "3", "4"),
        {
            "digital": F(bool, desc="level a digital input reads [nothing connected]", optional=True,
                         nullable=True),
            "analog": F(float, "[0, 5]", "volts", "voltage an analog input reads"),
        },
    ),
}

TOKEN_SCHEMA: dict = {
    "code": F(int, f"[{TOKEN_CODES.start}, {TOKEN_CODES.stop - 1}]", desc=f"marker code: {TOKEN_CODES_TEXT}"),
    "x": F(float, "[-50, 50]", "m", "east of the arena centre"),
    "y": F(float, "[-50, 50]", "m", "north of the arena centre"),
    "heading": F(float, "[-360, 360]", "degrees", "anticlockwise from +x", default=0.0),
}

ARENA_SCHEMA: dict = {
    "size": F(float, "[1, 100]", "m", "side of the square floor"),
    "token_size": F(float, "(0, 1]", "m", "token cube side"),
    "token_mass": F(float, "(0, 10]", "kg", "token mass"),
    "token_marker": F(float, "(0, 1]", "m", "token marker side with border"),
    "wall_marker": F(float, "(0, 1]", "m", "wall marker side with border"),
    "wall_marker_bottom": F(float, "[0, 2]", "m", "wall marker bottom edge above the floor"),
    "zone_width": F(float, "(0, 100]", "m", "zone length along its wall"),
    "zone_depth": F(float, "(0, 50]", "m", "zone depth into the arena"),
    "tokens": Rows(TOKEN_SCHEMA),
}

CPU_SCHEMA: dict = {
    "loop": F(float, "[0, 1000000]", "microseconds", "each loop iteration or call", default=2.0),
    "clock": F(float, "[0, 1000000]", "microseconds", "a clock read", default=10.0),
    "print": F(float, "[0, 1000000]", "microseconds", "a print", default=50.0),
    "api": F(float, "[0, 1000000]", "microseconds", "any other robot API call", default=20.0),
    "sleep": F(float, "[0, 1000000]", "microseconds", "the shortest sleep", default=1000.0),
}

_PATH = "a path (text)"
ROBOT_ENTRY_SCHEMA: dict = {
    "program": F(str, desc="the robot's Python program", allowed=_PATH + " to the robot's program"),
    "zone": F(int, f"[{TEAMS[0]}, {TEAMS[-1]}]", desc="zone and team [the position in the list, from 0]",
              optional=True),
    "config": F(str, desc="robot config file", allowed=_PATH + " to a robot config file", optional=True),
    **ROBOT_SCHEMA,
}

MATCH_SCHEMA: dict = {
    "seed": F(int, f"[0, {2**63 - 1}]", desc="the match seed", default=0),
    "duration": F(float, "(0, 3600]", "s", "match length", default=MATCH_SECONDS),
    "mode": F(str, desc="R.mode", choices=("dev", "comp"), default="dev"),
    "untrusted": F(bool, desc="hold robot code to the rules of --untrusted (engine/untrusted.py)", default=False),
    "arena": F(str, desc="arena file", allowed=_PATH + " to an arena file"),
    "cpu": CPU_SCHEMA,
    "robots": Rows(ROBOT_ENTRY_SCHEMA),
}

# The shape to_dict writes and from_dict reads: everything inline, no file names.
_DICT_ROBOT_SCHEMA: dict = {
    "program": ROBOT_ENTRY_SCHEMA["program"],
    "zone": ROBOT_ENTRY_SCHEMA["zone"],
    "config": ROBOT_SCHEMA,
}
_DICT_SCHEMA: dict = {
    "seed": MATCH_SCHEMA["seed"],
    "duration": MATCH_SCHEMA["duration"],
    "mode": MATCH_SCHEMA["mode"],
    "untrusted": MATCH_SCHEMA["untrusted"],
    "arena": ARENA_SCHEMA,
    "cpu": CPU_SCHEMA,
    "robots": Rows(_DICT_ROBOT_SCHEMA),
    "files": F(list, desc="embedded files", allowed="a list of [path, text] pairs"),
    "warnings": F(list, desc="warnings", allowed="a list of texts"),
}

MAX_ROBOTS = len(TEAMS)
_ARENA_FILE = "goldrush.toml"
_ROBOT_FILE = "minibot.toml"


# --------------------------------------------------------------------------------------------------
# Validation driven by the schema


@dataclass(frozen=True)
class _Src:
    """Where a layer of data came from: file name as shown to the user, and a location prefix."""

    name: str
    prefix: str = ""
    allow_none: bool = False  # from_dict: nullable keys may be null
    rel: str = ""  # the name relative to the match folder, for text that reaches the match file


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _key(k: str) -> str:
    """A key as TOML would spell it: bare if it can be, else quoted (so a message stays one line)."""
    if not isinstance(k, str):
        return repr(k)
    return k if _BARE_KEY.fullmatch(k) else json.dumps(k)


def _label(path: tuple[str, ...]) -> str:
    path = tuple(_key(k) for k in path)
    if len(path) == 1:
        return path[0]
    return f"[{'.'.join(path[:-1])}] {path[-1]}"


def _show(v: Any) -> str:
    if isinstance(v, bool):
        s = "true" if v else "false"
    elif v is None:
        s = "null"
    elif isinstance(v, str):
        s = json.dumps(v, ensure_ascii=False)
    elif isinstance(v, (int, float)):
        s = repr(v)
    elif isinstance(v, dict):
        s = "{...}" if v else "{}"
    elif isinstance(v, list):
        s = "[...]" if v else "[]"
    else:
        s = str(v)
    return s if len(s) <= 40 else s[:37] + "..."


def _kind_name(v: Any) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int):
        return "an integer"
    if isinstance(v, float):
        return "a float"
    if isinstance(v, str):
        return "text"
    if isinstance(v, list):
        return "an array"
    if isinstance(v, dict):
        return "a table"
    if v is None:
        return "null"
    if isinstance(v, (datetime.date, datetime.time)):
        return "a date/time"
    return f"a {type(v).__name__}"


def _fmt_num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() and abs(v) < 1e16 else repr(v)


def _allowed(field: Field, name: str) -> str:
    if field.allowed:
        return field.allowed
    if field.values:
        shown = [json.dumps(v) for v in field.values]
        return ", ".join(shown[:-1]) + " or " + shown[-1]
    unit = f" ({field.unit})" if field.unit else ""
    if field.words:
        plain = dataclasses.replace(field, words=())
        return _allowed(plain, name) + "".join(f", or {json.dumps(w)}" for w in field.words)
    if field.kind is bool:
        return "true or false"
    if field.kind is str:
        return " or ".join(json.dumps(c) for c in field.choices) if field.choices else "text"
    if field.kind is int:
        if field.lo is not None and not field.lo_open and not field.hi_open:
            return f"an integer {_fmt_num(field.lo)}-{_fmt_num(field.hi)}{unit}"
        return f"an integer{unit}"
    lo = f"{_fmt_num(field.lo)} {'<' if field.lo_open else '<='} " if field.lo is not None else ""
    hi = f" {'<' if field.hi_open else '<='} {_fmt_num(field.hi)}" if field.hi is not None else ""
    return f"a number {lo}{name}{hi}{unit}"


def _table_allowed(node: Any, path: tuple[str, ...]) -> str:
    if isinstance(node, Pins):
        return f"a table of pins {', '.join(node.keys)}"
    if isinstance(node, Rows):
        return f"an array of tables ([[{path[-1]}]])"
    return f"a table with keys {', '.join(node)}"


def _fail(src: _Src, path: tuple[str, ...], what: str, allowed: str) -> ConfigError:
    where = f"{src.prefix}{_label(path)}" if path else src.prefix.rstrip(": ")
    return ConfigError(f"{src.name}: {where + ': ' if where else ''}{what}; {allowed}")


def _unknown(src: _Src, path: tuple[str, ...], key: str, valid: Sequence[str]) -> ConfigError:
    near = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.6) if isinstance(key, str) else []
    hint = f"did you mean '{near[0]}'?" if near else f"allowed keys: {', '.join(valid)}"
    return _fail(src, path + (key,), "unknown key", hint)


def _check_field(v: Any, field: Field, src: _Src, path: tuple[str, ...]) -> None:
    name = path[-1]
    allowed = "allowed: " + _allowed(field, name)
    if v is None and field.nullable and src.allow_none:
        return
    if field.values:
        if not any(v == x and type(v) is type(x) for x in field.values):
            raise _fail(src, path, f"{_show(v)} is not one of the choices", allowed)
        return
    if field.words and isinstance(v, str):
        if v not in field.words:
            raise _fail(src, path, f"{_show(v)} is not a number nor {' or '.join(map(json.dumps, field.words))}",
                        allowed)
        return
    kind = field.kind
    ok = (
        (kind is float and isinstance(v, (int, float)) and not isinstance(v, bool))
        or (kind is int and isinstance(v, int) and not isinstance(v, bool))
        or (kind is bool and isinstance(v, bool))
        or (kind is str and isinstance(v, str))
        or (kind is list and isinstance(v, list))
    )
    if not ok:
        raise _fail(src, path, "null is not allowed" if v is None else f"{_show(v)} is {_kind_name(v)}", allowed)
    if kind is float and isinstance(v, float) and not math.isfinite(v):
        raise _fail(src, path, f"{_show(v)} is not a finite number", allowed)
    if kind in (int, float) and field.lo is not None:
        below = v <= field.lo if field.lo_open else v < field.lo
        above = v >= field.hi if field.hi_open else v > field.hi
        if below or above:
            raise _fail(src, path, f"{_show(v)} is out of range", allowed)
    if field.choices and v not in field.choices:
        raise _fail(src, path, f"{_show(v)} is not one of the choices", allowed)
    if kind is str and "\0" in v:
        raise _fail(src, path, "contains a NUL character", allowed)


def _check(data: Any, node: Any, src: _Src, path: tuple[str, ...]) -> None:
    """Validate one layer (a file's dict, or part of it) against a schema node; raise ConfigError."""
    if isinstance(node, Field):
        _check_field(data, node, src, path)
        return
    if isinstance(node, Rows):
        if not isinstance(data, list):
            raise _fail(src, path, f"{_show(data)} is {_kind_name(data)}", "allowed: " + _table_allowed(node, path))
        for i, row in enumerate(data):
            row_src = _Src(src.name, f"{src.prefix}[[{path[-1]}]] {i + 1}: ", src.allow_none)
            if not isinstance(row, dict):
                raise _fail(row_src, (), f"{_show(row)} is {_kind_name(row)}",
                            "allowed: " + _table_allowed(node.item, path))
            _check(row, node.item, row_src, ())
            for key, field in node.item.items():
                if isinstance(field, Field) and key not in row and field.default is _MISSING and not field.optional:
                    raise _fail(row_src, (key,), "missing", "allowed: " + _allowed(field, key))
        return
    if not isinstance(data, dict):
        raise _fail(src, path, f"{_show(data)} is {_kind_name(data)}", "allowed: " + _table_allowed(node, path))
    keys = node.keys if isinstance(node, Pins) else tuple(node)
    for key, value in data.items():
        if key not in keys:
            if isinstance(node, Pins):
                raise _fail(src, path + (key,), "unknown pin", f"allowed: pins {', '.join(keys)}")
            raise _unknown(src, path, key, keys)
        _check(value, node.item if isinstance(node, Pins) else node[key], src, path + (key,))


def _overlay(base: dict, over: dict, node: Any, origins: dict, layer: int, path: tuple = ()) -> dict:
    """Deep-merge a validated layer over base; arrays of tables (tokens) are replaced whole.

    origins maps each leaf path that `over` sets to `layer`, so cross-checks can blame the right file.
    """
    out = dict(base)
    for key, value in over.items():
        child = node.item if isinstance(node, Pins) else node[key]
        if isinstance(child, (dict, Pins)):
            out[key] = _overlay(base.get(key, {}), value, child, origins, layer, path + (key,))
        else:
            out[key] = value
            origins[path + (key,)] = layer
    return out


# --------------------------------------------------------------------------------------------------
# Files


def _parse_toml(text: str, name: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        msg = str(err)
        m = re.match(r"^(.*) \(at line (\d+), column (\d+)\)$", msg, re.S)
        if m:
            raise ConfigError(f"{name}: line {m.group(2)}, column {m.group(3)}: invalid TOML: {m.group(1)}") from None
        m = re.match(r"^(.*) \(at end of document\)$", msg, re.S)
        if m:
            raise ConfigError(f"{name}: at end of document: invalid TOML: {m.group(1)}") from None
        raise ConfigError(f"{name}: invalid TOML: {msg}") from None


def _read_text(path: Path, name: str, what: str) -> str:
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{name}: no such file; allowed: a path to an existing {what}") from None
    except IsADirectoryError:
        raise ConfigError(f"{name}: is a folder; allowed: a path to an existing {what}") from None
    except (OSError, ValueError) as err:
        reason = getattr(err, "strerror", None) or str(err)
        raise ConfigError(f"{name}: cannot be read ({reason}); allowed: a path to an existing {what}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(f"{name}: byte {err.start} is not UTF-8 text; allowed: a UTF-8 TOML {what}") from None


def _builtin(filename: str) -> tuple[dict, _Src]:
    text = importlib.resources.files("robocon.configs").joinpath(filename).read_text(encoding="utf-8")
    src = _Src(f"{filename} (built-in)")
    return _parse_toml(text, src.name), src


def _display(name_dir: str, given: str) -> str:
    """The path a user would type from where they are: the naming file's folder joined with `given`."""
    return os.path.normpath(os.path.join(name_dir, given)) if name_dir else given


def _rel_to(base_dir: Path, given: str) -> str:
    """`given` if relative; an absolute path made relative to base_dir so that none reaches the log."""
    if not os.path.isabs(given):
        return given
    try:
        return Path(os.path.relpath(given, base_dir)).as_posix()
    except ValueError:  # another drive on Windows: keep only what can be kept
        return given


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


# --------------------------------------------------------------------------------------------------
# Building the dataclasses from merged, validated dicts


def _float(v: Any) -> float | None:
    return None if v is None else float(v)


def _width(v: Any) -> float | str:
    return v if isinstance(v, str) else float(v)


def _build_robot(d: dict, srcs: Sequence[_Src]) -> RobotConfig:
    for section, node in ROBOT_SCHEMA.items():
        if isinstance(node, dict):
            for key, field in node.items():
                derived = (section, key) == ("camera", "forward")
                if key not in d.get(section, {}) and not field.optional and not derived:
                    raise _fail(srcs[0], (section, key), "missing from the built-in defaults",
                                "allowed: a complete minibot.toml")
    s, b, dr, c = d["start"], d["body"], d["drive"], d["camera"]
    body = BodySize(float(b["width"]), float(b["length"]), float(b["height"]), float(b["mass"]))
    forward = c.get("forward")
    if forward is None:
        forward = body.length / 2
    gpio = d.get("gpio", {})
    pins = []
    for key in ROBOT_SCHEMA["gpio"].keys:
        p = gpio.get(key, {})
        if "analog" not in p:
            raise _fail(srcs[0], ("gpio", key), "missing from the built-in defaults",
                        "allowed: a complete minibot.toml")
        digital = p.get("digital")
        pins.append(Pin(None if digital is None else bool(digital), float(p["analog"])))
    return RobotConfig(
        start=Start(float(s["x"]), float(s["y"]), float(s["heading"]),
                    float(s["jitter_xy"]), float(s["jitter_heading"])),
        body=body,
        drive=Drive(float(dr["axle"]), float(dr["base_speed"]), float(dr["motor_noise"])),
        camera=Camera(
            height=float(c["height"]),
            forward=float(forward),
            pitch=float(c["pitch"]),
            fov=_float(c.get("fov")),
            min_pixels=float(c["min_pixels"]),
            pixel_noise=float(c["pixel_noise"]),
            motion_blur=bool(c["motion_blur"]),
            latency=float(c["latency"]),
            assumed_marker_width=_width(c["assumed_marker_width"]),
            corner_noise=float(c["corner_noise"]),
        ),
        gpio=tuple(pins),  # type: ignore[arg-type]
        python=d["python"],
    )


def _resolve_robot(layers: Sequence[tuple[_Src, dict]]) -> tuple[RobotConfig, dict]:
    """Validate and merge robot-config layers (lowest precedence first) over the built-in minibot."""
    merged, origins, srcs = _merge_layers(_ROBOT_FILE, ROBOT_SCHEMA, layers)
    return _build_robot(merged, srcs), {"origins": origins, "srcs": srcs}


def _merge_layers(builtin: str, schema: dict, layers: Sequence[tuple[_Src, dict]]) -> tuple[dict, dict, list]:
    """The built-in file under `layers` (lowest precedence first), each validated against
    `schema`: (merged values, key path -> index into srcs of the layer that set it, srcs)."""
    base, bsrc = _builtin(builtin)
    _check(base, schema, bsrc, ())
    srcs = [bsrc]
    origins: dict = {}
    merged = _overlay({}, base, schema, origins, 0)
    for src, data in layers:
        _check(data, schema, src, ())
        srcs.append(src)
        merged = _overlay(merged, data, schema, origins, len(srcs) - 1)
    return merged, origins, srcs


def _resolve_arena(layers: Sequence[tuple[_Src, dict]]) -> ArenaConfig:
    """Validate and merge arena layers over the built-in Gold Rush arena; then cross-check."""
    merged, origins, srcs = _merge_layers(_ARENA_FILE, ARENA_SCHEMA, layers)
    for key, field in ARENA_SCHEMA.items():
        if isinstance(field, Field) and key not in merged:
            raise _fail(srcs[0], (key,), "missing from the built-in defaults", "allowed: a complete goldrush.toml")
    heading0 = TOKEN_SCHEMA["heading"].default
    tokens = tuple(
        TokenPlacement(int(t["code"]), float(t["x"]), float(t["y"]), float(t.get("heading", heading0)))
        for t in merged.get("tokens", [])
    )
    arena = ArenaConfig(
        size=float(merged["size"]),
        token_size=float(merged["token_size"]),
        token_mass=float(merged["token_mass"]),
        token_marker=float(merged["token_marker"]),
        wall_marker=float(merged["wall_marker"]),
        wall_marker_bottom=float(merged["wall_marker_bottom"]),
        zone_width=float(merged["zone_width"]),
        zone_depth=float(merged["zone_depth"]),
        tokens=tokens,
    )

    def blame(*keys: str) -> _Src:
        return srcs[max(origins.get((k,), 0) for k in keys)]

    if arena.token_marker > arena.token_size:
        raise _fail(blame("token_marker", "token_size"), ("token_marker",),
                    f"{_show(arena.token_marker)} is larger than token_size {_show(arena.token_size)}",
                    "allowed: a marker no larger than the token's face")
    if arena.zone_width > arena.size:
        raise _fail(blame("zone_width", "size"), ("zone_width",),
                    f"{_show(arena.zone_width)} is longer than the {_fmt_num(arena.size)} m wall",
                    "allowed: a number 0 < zone_width <= size (m)")
    if arena.zone_depth > arena.size / 2:
        raise _fail(blame("zone_depth", "size"), ("zone_depth",),
                    f"{_show(arena.zone_depth)} reaches past the arena centre",
                    "allowed: a number 0 < zone_depth <= size / 2 (m)")
    tok_src = blame("tokens", "size", "token_size")
    tok_prefix = tok_src.prefix
    seen: dict[int, int] = {}
    half = arena.size / 2
    for i, t in enumerate(arena.tokens):
        row = _Src(tok_src.name, f"{tok_prefix}[[tokens]] {i + 1}: ")
        if t.code in seen:
            raise _fail(row, ("code",), f"{t.code} is already used by [[tokens]] {seen[t.code] + 1}",
                        f"allowed: each code {TOKEN_CODES.start}-{TOKEN_CODES.stop - 1} at most once")
        seen[t.code] = i
        corners = box_corners([(t.x, t.y, math.radians(t.heading))], arena.token_size, arena.token_size)[0]
        out_x, out_y = (bool(np.abs(corners[:, k]).max() > half + 1e-9) for k in (0, 1))
        if out_x or out_y:
            raise _fail(row, ("x" if out_x else "y",),
                        f"token {t.code} at ({_fmt_num(t.x)}, {_fmt_num(t.y)}) is not inside the "
                        f"{_fmt_num(arena.size)} m arena",
                        f"allowed: the whole {_fmt_num(arena.token_size)} m token inside "
                        f"-{_fmt_num(half)} <= x, y <= {_fmt_num(half)}")
    return arena


def _footprint(start: Start, body: BodySize) -> list[tuple[float, float]]:
    """Body corners in the zone frame (x into the arena from the wall, y along it)."""
    return box_corners([(start.x, start.y, math.radians(start.heading))], body.length, body.width)[0].tolist()


def _check_start(cfg: RobotConfig, meta: dict, arena: ArenaConfig, zone: int, fallback: _Src) -> str | None:
    """Refuse a start whose body is not inside the arena; return a warning if not inside its zone."""
    origins, srcs = meta["origins"], meta["srcs"]
    layer = max((n for p, n in origins.items() if p[0] == "start" or p in (("body", "length"), ("body", "width"))),
                default=0)
    src = srcs[layer] if layer > 0 else fallback
    corners = _footprint(cfg.start, cfg.body)
    eps = 1e-9
    where = (f"(x={_fmt_num(cfg.start.x)}, y={_fmt_num(cfg.start.y)}, heading={_fmt_num(cfg.start.heading)})")
    half = arena.size / 2
    if not all(-eps <= x <= arena.size + eps and -half - eps <= y <= half + eps for x, y in corners):
        raise _fail(src, ("start",), f"the robot at {where} is not inside the {_fmt_num(arena.size)} m arena",
                    "allowed: a start pose with the whole body inside the arena "
                    "(x from the zone's wall, y along it)")
    x0, y0, x1, y1 = zone_frame_rect(arena)
    if not all(x0 - eps <= x <= x1 + eps and y0 - eps <= y <= y1 + eps for x, y in corners):
        return (f"{src.rel or src.name}: {src.prefix}[start]: the robot at {where} is not entirely inside "
                f"zone {zone}; allowed for test set-ups, the match goes ahead")
    return None


# --------------------------------------------------------------------------------------------------
# Public API


def load_robot_config(path: str | Path | None, overrides: Mapping | None = None) -> RobotConfig:
    """The built-in minibot, overlaid by the robot file at `path` (if any), then by `overrides`."""
    layers: list[tuple[_Src, dict]] = []
    if path is not None:
        name = str(path)
        layers.append((_Src(name), _parse_toml(_read_text(Path(path), name, "robot config file"), name)))
    if overrides is not None:
        layers.append((_Src("overrides"), _plain(overrides)))
    return _resolve_robot(layers)[0]


def load_arena(path: str | Path | None) -> ArenaConfig:
    """The built-in Gold Rush arena, or it overlaid by the arena file at `path`."""
    layers: list[tuple[_Src, dict]] = []
    if path is not None:
        name = str(path)
        layers.append((_Src(name), _parse_toml(_read_text(Path(path), name, "arena file"), name)))
    return _resolve_arena(layers)


def _plain(m: Any) -> Any:
    """Mappings to dicts, int keys (gpio pins) to text, tuples to lists: code-built overrides then
    validate like TOML data."""
    if isinstance(m, Mapping):
        return {(str(k) if isinstance(k, int) and not isinstance(k, bool) else k): _plain(v) for k, v in m.items()}
    if isinstance(m, tuple):
        return [_plain(v) for v in m]
    return m


def _defaults(schema: dict, data: dict) -> dict:
    """The keys of a match-level table that have schema defaults, filled in where `data` omits them."""
    return {k: data.get(k, f.default) for k, f in schema.items()
            if isinstance(f, Field) and f.default is not _MISSING}


def _robots_common(rows: list, src: _Src) -> list[int]:
    """Count and zones of the robot rows (already type-checked): 1-4 robots, unique zones."""
    if not rows:
        raise _fail(src, ("robots",), "no robots given", "allowed: 1 to 4 [[robots]] tables")
    if len(rows) > MAX_ROBOTS:
        raise _fail(src, ("robots",), f"{len(rows)} robots given", "allowed: 1 to 4 [[robots]] tables, one per zone")
    zones: list[int] = []
    for i, row in enumerate(rows):
        zone = row.get("zone", i)
        if zone in zones:
            j = zones.index(zone)
            how = "given" if "zone" in row else "defaulted from its place in the list"
            raise _fail(_Src(src.name, f"[[robots]] {i + 1}: "), ("zone",),
                        f"{zone} ({how}) is already taken by [[robots]] {j + 1}",
                        f"allowed: a different zone {TEAMS[0]}-{TEAMS[-1]} for each robot (the default is the "
                        "position in the list, from 0)")
        zones.append(zone)
    return zones


def load_match(path: str | Path) -> MatchConfig:
    """Load and validate a match file and every file it names (paths relative to the match file)."""
    name = str(path)
    text = _read_text(Path(path), name, "match file")
    data = _parse_toml(text, name)
    src = _Src(name)
    _check(data, MATCH_SCHEMA, src, ())
    base_dir = Path(path).absolute().parent
    name_dir = os.path.dirname(name)
    files: list[tuple[str, str]] = [(Path(path).name, text)]
    seen_files: set[Path] = set()

    arena_layers: list[tuple[_Src, dict]] = []
    if "arena" in data:
        given = data["arena"]
        aname = _display(name_dir, given)
        atext = _read_text(base_dir / given, aname, "arena file")
        arena_layers.append((_Src(aname, rel=_rel_to(base_dir, given)), _parse_toml(atext, aname)))
        files.append((_rel_to(base_dir, given), atext))
        seen_files.add((base_dir / given).absolute())
    arena = _resolve_arena(arena_layers)

    rows = data.get("robots", [])
    zones = _robots_common(rows, src)
    entries: list[RobotEntry] = []
    warnings: list[str] = []
    for i, row in enumerate(rows):
        rsrc = _Src(name, f"[[robots]] {i + 1}: ", rel=Path(path).name)
        layers: list[tuple[_Src, dict]] = []
        if "config" in row:
            given = row["config"]
            cname = _display(name_dir, given)
            ctext = _read_text(base_dir / given, cname, "robot config file")
            layers.append((_Src(cname, rel=_rel_to(base_dir, given)), _parse_toml(ctext, cname)))
            key = (base_dir / given).absolute()
            if key not in seen_files:
                seen_files.add(key)
                files.append((_rel_to(base_dir, given), ctext))
        inline = {k: v for k, v in row.items() if k in ROBOT_SCHEMA}
        if inline:
            layers.append((rsrc, inline))
        cfg, meta = _resolve_robot(layers)
        warning = _check_start(cfg, meta, arena, zones[i], rsrc)
        if warning:
            warnings.append(warning)
        program = _rel_to(base_dir, row["program"])
        program_path = base_dir / program
        if not _is_file(program_path):
            raise _fail(rsrc, ("program",), f"{_show(row['program'])} is not an existing file "
                        f"(looked for {_display(name_dir, row['program'])})",
                        f"allowed: a path to the robot's program, relative to {name}")
        entries.append(RobotEntry(zones[i], program, program_path, cfg))

    return _match_config(data, arena, entries, base_dir, files, warnings)


def _match_config(data: dict, arena: ArenaConfig, entries: list, base_dir: Path, files, warnings) -> MatchConfig:
    """A MatchConfig from a validated match document's top-level keys (defaults filled in) and
    its resolved parts; the robots in zone order."""
    top = _defaults(MATCH_SCHEMA, data)
    cpu = _defaults(CPU_SCHEMA, data.get("cpu", {}))
    return MatchConfig(
        seed=int(top["seed"]),
        duration=float(top["duration"]),
        mode=str(top["mode"]),
        untrusted=bool(top["untrusted"]),
        arena=arena,
        robots=tuple(sorted(entries, key=lambda e: e.zone)),
        cpu=CpuCosts(**{k: float(v) for k, v in cpu.items()}),
        base_dir=base_dir,
        files=tuple((p, t) for p, t in files),
        warnings=tuple(warnings),
    )


def match_from_programs(programs: Sequence[str], base_dir: Path) -> MatchConfig:
    """A dev match from command-line programs: zones 0, 1, ... in order, all defaults, seed 0, 180 s."""
    src = _Src("command line")
    if not programs:
        raise ConfigError("command line: no programs given; allowed: 1 to 4 robot programs, one per zone")
    if len(programs) > MAX_ROBOTS:
        raise ConfigError(f"command line: {len(programs)} programs given; allowed: 1 to 4 robot programs, "
                          "one per zone")
    base_dir = Path(base_dir).absolute()
    arena = _resolve_arena([])
    entries = []
    for zone, given in enumerate(programs):
        given = str(given)
        _check_field(given, ROBOT_ENTRY_SCHEMA["program"], src, ("program",))
        program = _rel_to(base_dir, given)
        program_path = base_dir / program
        if not _is_file(program_path):
            raise ConfigError(f"{given}: no such file; allowed: a path to an existing robot program")
        cfg, _ = _resolve_robot([])
        entries.append(RobotEntry(zone, program, program_path, cfg))
    top = _defaults(MATCH_SCHEMA, {})
    return MatchConfig(
        seed=int(top["seed"]),
        duration=float(top["duration"]),
        mode=str(top["mode"]),
        arena=arena,
        robots=tuple(entries),
        cpu=CpuCosts(**{k: float(v) for k, v in _defaults(CPU_SCHEMA, {}).items()}),
        base_dir=base_dir,
        files=(),
    )


def with_overrides(match: MatchConfig, *, seed: int | None = None, duration: float | None = None,
                   untrusted: bool = False) -> MatchConfig:
    """The match with a command-line --seed / --duration applied, validated like the match file;
    untrusted=True (--untrusted) makes it untrusted (a match file's `untrusted = true` stays)."""
    changes: dict[str, Any] = {}
    if untrusted:
        changes["untrusted"] = True
    if seed is not None:
        _check_field(seed, MATCH_SCHEMA["seed"], _Src("command line"), ("--seed",))
        changes["seed"] = int(seed)
    if duration is not None:
        _check_field(duration, MATCH_SCHEMA["duration"], _Src("command line"), ("--duration",))
        changes["duration"] = float(duration)
    return dataclasses.replace(match, **changes)


def _robot_to_dict(c: RobotConfig) -> dict:
    return {
        "start": dataclasses.asdict(c.start),
        "body": dataclasses.asdict(c.body),
        "drive": dataclasses.asdict(c.drive),
        "camera": dataclasses.asdict(c.camera),
        "gpio": {str(i + 1): dataclasses.asdict(p) for i, p in enumerate(c.gpio)},
        "python": c.python,
    }


def to_dict(match: MatchConfig) -> dict:
    """The fully resolved match as JSON-ready data: every value explicit, relative paths, no base_dir."""
    arena = dataclasses.asdict(match.arena)
    arena["tokens"] = [dataclasses.asdict(t) for t in match.arena.tokens]
    return {
        "seed": match.seed,
        "duration": match.duration,
        "mode": match.mode,
        "arena": arena,
        "cpu": dataclasses.asdict(match.cpu),
        "robots": [
            {"zone": r.zone, "program": r.program, "config": _robot_to_dict(r.config)} for r in match.robots
        ],
        "files": [[p, t] for p, t in match.files],
        "warnings": list(match.warnings),
        # Only when set: the files of every other match stay as they were, byte for byte.
        **({"untrusted": True} if match.untrusted else {}),
    }


def from_dict(d: dict, base_dir: Path) -> MatchConfig:
    """The inverse of to_dict (program_path = base_dir / program), validated like the loaders.

    Program files are not required to exist: a re-simulation reads them from the match file.
    """
    src = _Src("match config", allow_none=True)
    _check(d, _DICT_SCHEMA, src, ())
    files = d.get("files", [])
    for i, pair in enumerate(files):
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(s, str) for s in pair)):
            raise _fail(src, ("files",), f"entry {i + 1} is {_show(pair)}", "allowed: a list of [path, text] pairs")
    warnings = d.get("warnings", [])
    if not all(isinstance(w, str) for w in warnings):
        raise _fail(src, ("warnings",), "holds a non-text entry", "allowed: a list of texts")
    arena = _resolve_arena([(src, d["arena"])] if "arena" in d else [])
    rows = d.get("robots", [])
    zones = _robots_common(rows, src)
    base_dir = Path(base_dir)
    entries = []
    for i, row in enumerate(rows):
        rsrc = _Src(src.name, f"[[robots]] {i + 1}: ", allow_none=True)
        cfg, meta = _resolve_robot([(rsrc, row["config"])] if "config" in row else [])
        _check_start(cfg, meta, arena, zones[i], rsrc)
        entries.append(RobotEntry(zones[i], row["program"], base_dir / row["program"], cfg))
    return _match_config(d, arena, entries, base_dir, files, warnings)
