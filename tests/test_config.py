"""Tests for robocon.engine.config: defaults (SPEC 5), the standard layout (SPEC 2), layering, errors."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import STANDARD
from robocon.engine.config import (
    ArenaConfig,
    ConfigError,
    CpuCosts,
    MatchConfig,
    Pin,
    RobotConfig,
    from_dict,
    load_arena,
    load_match,
    load_robot_config,
    match_from_programs,
    to_dict,
    with_overrides,
)


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture
def bot(tmp_path: Path) -> Path:
    return write(tmp_path / "bot.py", "print('hello')\n")


def load_err(path: Path) -> str:
    with pytest.raises(ConfigError) as info:
        load_match(path)
    return str(info.value)


# ------------------------------------------------------------------------------------------ defaults


def test_robot_defaults_are_the_2019_minibot():
    c = load_robot_config(None)
    assert isinstance(c, RobotConfig)
    assert (c.start.x, c.start.y, c.start.heading) == (0.25, 0.0, 0.0)
    assert (c.start.jitter_xy, c.start.jitter_heading) == (0.005, 0.5)   # SPEC 5: put down by hand
    assert (c.body.width, c.body.length, c.body.height, c.body.mass) == (0.30, 0.40, 0.30, 1.5)
    assert (c.drive.axle, c.drive.base_speed, c.drive.motor_noise) == (0.26, 0.5, 0.05)
    cam = c.camera
    assert cam.height == 0.20
    assert cam.forward == 0.20  # length / 2, the front face
    assert cam.pitch == 0.0
    assert cam.fov is None
    assert cam.min_pixels == 40.0
    assert cam.pixel_noise == 5.0
    assert cam.motion_blur is True
    assert cam.latency == 0.64
    assert cam.assumed_marker_width == 0.1    # SPEC 4: what the 2019 library told libkoki
    assert cam.corner_noise == 0.3
    assert c.gpio == (Pin(None, 0.0),) * 4   # nothing connected
    assert all(type(v) is float for v in (c.start.x, c.body.mass, c.camera.min_pixels, c.gpio[0].analog))


def test_arena_defaults():
    a = load_arena(None)
    assert isinstance(a, ArenaConfig)
    assert a.size == 6.0
    assert a.token_size == 0.11
    assert a.token_mass == 0.05
    assert a.token_marker == 0.10
    assert a.wall_marker == 0.25
    assert a.wall_marker_bottom == 0.05
    assert a.zone_width == 2.0
    assert a.zone_depth == 0.5


def test_match_defaults_from_command_line(tmp_path, bot):
    m = match_from_programs(["bot.py"], tmp_path)
    assert isinstance(m, MatchConfig)
    assert (m.seed, m.duration, m.mode) == (0, 180.0, "dev")
    assert m.cpu == CpuCosts(loop=2.0, clock=10.0, print=50.0, api=20.0, sleep=1000.0)
    assert m.arena == load_arena(None)
    assert m.robots[0].config == load_robot_config(None)
    assert m.files == () and m.warnings == ()


def test_match_file_defaults(tmp_path, bot):
    m = load_match(write(tmp_path / "m.toml", '[[robots]]\nprogram = "bot.py"\n'))
    assert (m.seed, m.duration, m.mode) == (0, 180.0, "dev")
    assert m.cpu == CpuCosts(2.0, 10.0, 50.0, 20.0, 1000.0)
    assert m.robots[0].zone == 0
    assert m.warnings == ()  # the default start (0.05..0.45 m deep, +-0.15 m) lies inside the zone




def test_standard_layout():
    tokens = load_arena(None).tokens
    assert len(tokens) == 21
    by_code = {t.code: (t.x, t.y) for t in tokens}
    assert len(by_code) == 21
    assert by_code == STANDARD
    assert all(t.heading == 0.0 for t in tokens)
    # spot checks by hand
    assert by_code[32] == (-0.75, 0.75)
    assert by_code[40] == (0.75, -0.75)
    assert by_code[42] == (1.625, 0)
    assert by_code[47] == (0, -1.625)
    assert by_code[53] == (0, 1.625)


def test_gold_in_front_of_each_zone_is_one_of_each_other_team():
    tokens = [t for t in load_arena(None).tokens if t.code >= 42]
    # zone 0 west x=-1.625, 1 north y=1.625, 2 east x=1.625, 3 south y=-1.625
    lines = {0: lambda t: t.x == -1.625, 1: lambda t: t.y == 1.625, 2: lambda t: t.x == 1.625,
             3: lambda t: t.y == -1.625}
    for zone, on_line in lines.items():
        owners = sorted((t.code - 42) // 3 for t in tokens if on_line(t))
        assert owners == sorted({0, 1, 2, 3} - {zone})


# ------------------------------------------------------------------------------------------ layering


def test_camera_forward_follows_length(tmp_path):
    r = write(tmp_path / "r.toml", "[body]\nlength = 0.5\n")
    assert load_robot_config(r).camera.forward == 0.25
    assert load_robot_config(None, {"body": {"length": 0.36}}).camera.forward == 0.18
    both = load_robot_config(r, {"camera": {"forward": 0.1}})
    assert both.camera.forward == 0.1 and both.body.length == 0.5


def test_inline_beats_robot_file_beats_defaults(tmp_path, bot):
    write(tmp_path / "r.toml", "[drive]\nbase_speed = 0.7\naxle = 0.2\n[camera]\nfov = 62.2\n")
    m = load_match(write(tmp_path / "m.toml",
                         '[[robots]]\nprogram = "bot.py"\nconfig = "r.toml"\n'
                         "[robots.drive]\nbase_speed = 0.9\n"
                         "[robots.gpio.3]\ndigital = true\n"))
    c = m.robots[0].config
    assert c.drive.base_speed == 0.9  # inline
    assert c.drive.axle == 0.2  # robot file
    assert c.drive.motor_noise == 0.05  # default
    assert c.camera.fov == 62.2
    assert c.gpio[2] == Pin(True, 0.0) and c.gpio[0] == Pin(None, 0.0)


def test_inline_table_syntax_and_int_as_float(tmp_path, bot):
    m = load_match(write(tmp_path / "m.toml", '[[robots]]\nprogram = "bot.py"\nbody = {mass = 2}\n'))
    assert m.robots[0].config.body.mass == 2.0 and type(m.robots[0].config.body.mass) is float


def test_relative_paths_resolve_against_the_naming_file(tmp_path, monkeypatch):
    write(tmp_path / "progs" / "bot.py", "pass\n")
    write(tmp_path / "a" / "b" / "robots" / "r.toml", "[body]\nmass = 3.0\n")
    write(tmp_path / "a" / "b" / "arenas" / "x.toml", "token_mass = 0.07\n")
    mpath = write(tmp_path / "a" / "b" / "match.toml",
                  'arena = "arenas/x.toml"\n[[robots]]\nprogram = "../../progs/bot.py"\n'
                  'config = "robots/r.toml"\n')
    monkeypatch.chdir(tmp_path / "progs")  # the current folder must not matter
    m = load_match(mpath)
    r = m.robots[0]
    assert r.program == "../../progs/bot.py"
    assert r.program_path.resolve() == (tmp_path / "progs" / "bot.py").resolve()
    assert r.config.body.mass == 3.0
    assert m.arena.token_mass == 0.07
    assert m.base_dir.resolve() == (tmp_path / "a" / "b").resolve()
    assert [p for p, _ in m.files] == ["match.toml", "arenas/x.toml", "robots/r.toml"]
    assert m.files[2][1] == "[body]\nmass = 3.0\n"


def test_zones_default_to_list_order_and_robots_sort_by_zone(tmp_path, bot):
    m = load_match(write(tmp_path / "m.toml",
                         '[[robots]]\nprogram = "bot.py"\nzone = 3\n'
                         '[[robots]]\nprogram = "bot.py"\n'))
    assert [r.zone for r in m.robots] == [1, 3]


def test_arena_file_overrides_keys_and_replaces_tokens(tmp_path):
    a = load_arena(write(tmp_path / "a.toml", "zone_depth = 0.6\n[[tokens]]\ncode = 41\nx = 1\ny = -2\n"))
    assert a.zone_depth == 0.6 and a.size == 6.0
    assert [(t.code, t.x, t.y, t.heading) for t in a.tokens] == [(41, 1.0, -2.0, 0.0)]
    assert load_arena(write(tmp_path / "e.toml", "tokens = []\n")).tokens == ()
    keep = load_arena(write(tmp_path / "k.toml", "token_mass = 0.1\n"))
    assert len(keep.tokens) == 21 and keep.token_mass == 0.1


def test_start_outside_zone_warns(tmp_path, bot):
    m = load_match(write(tmp_path / "m.toml", '[[robots]]\nprogram = "bot.py"\nzone = 2\nstart = {x = 1.5}\n'))
    assert m.robots[0].config.start.x == 1.5
    assert len(m.warnings) == 1 and "m.toml" in m.warnings[0] and "zone 2" in m.warnings[0]


# ------------------------------------------------------------------------------------------ errors


@pytest.mark.parametrize(
    "text, needles",
    [
        ('[[robots]]\nprogram = "bot.py"\n[robots.drive]\nbase_sped = 1\n', ["base_sped", "did you mean 'base_speed'"]),
        ('sed = 1\n[[robots]]\nprogram = "bot.py"\n', ["sed", "did you mean 'seed'"]),
        ('seed = 1.5\n[[robots]]\nprogram = "bot.py"\n', ["seed", "float", "integer"]),
        ('[[robots]]\nprogram = "bot.py"\nbody = {mass = true}\n', ["[body] mass", "boolean"]),
        ('[[robots]]\nprogram = "bot.py"\nbody = {mass = "heavy"}\n', ["[body] mass", "text"]),
        ('[[robots]]\nprogram = "bot.py"\nzone = 5\n', ["[[robots]] 1: zone", "out of range", "0-3"]),
        ('[[robots]]\nprogram = "bot.py"\ncamera = {fov = 180.0}\n', ["[camera] fov", "out of range", "180"]),
        ('[[robots]]\nprogram = "bot.py"\ncamera = {pitch = -90}\n', ["[camera] pitch", "out of range"]),
        ('[[robots]]\nprogram = "bot.py"\ndrive = {motor_noise = 1.0}\n', ["[drive] motor_noise", "< 1"]),
        ('[[robots]]\nprogram = "bot.py"\ncamera = {latency = -0.1}\n', ["[camera] latency", "out of range"]),
        ('[[robots]]\nprogram = "bot.py"\nbody = {width = 0}\n', ["[body] width", "0 < width"]),
        ('[[robots]]\nprogram = "bot.py"\nstart = {y = nan}\n', ["[start] y", "finite"]),
        ('duration = 0\n[[robots]]\nprogram = "bot.py"\n', ["duration", "0 < duration"]),
        ('mode = "race"\n[[robots]]\nprogram = "bot.py"\n', ["mode", '"dev" or "comp"']),
        ('[cpu]\nprint = -1\n[[robots]]\nprogram = "bot.py"\n', ["[cpu] print", "out of range"]),
        ('[[robots]]\nprogram = "bot.py"\n[[robots]]\nprogram = "bot.py"\nzone = 0\n', ["[[robots]] 2: zone", "taken"]),
        ('[[robots]]\nprogram = "bot.py"\nzone = 1\n[[robots]]\nprogram = "bot.py"\n', ["[[robots]] 2: zone", "taken"]),
        ('[[robots]]\nprogram = "nobot.py"\n', ["[[robots]] 1: program", "nobot.py"]),
        ('[[robots]]\nzone = 1\n', ["[[robots]] 1: program", "missing"]),
        ('[[robots]]\nprogram = "bot.py"\n' * 5, ["robots", "5 robots", "1 to 4"]),
        ("seed = 1\n", ["robots", "no robots"]),
        ('[[robots]]\nprogram = "bot.py"\n[robots.gpio.5]\ndigital = true\n', ["[gpio] 5", "pins 1, 2, 3, 4"]),
        ('[[robots]]\nprogram = "bot.py"\nstart = {x = 5.9}\n', ["[[robots]] 1: start", "not inside"]),
        ('[[robots]]\nprogram = "bot.py"\nconfig = "missing.toml"\n', ["missing.toml", "no such file"]),
        ('[[robots]]\nprogram = "bot.py"\ncamera = {assumed_marker_width = "True"}\n',
         ["[camera] assumed_marker_width", '"True" is not a number nor "true"', '0 < assumed_marker_width <= 1 (m), or "true"']),
        ('[[robots]]\nprogram = "bot.py"\ncamera = {assumed_marker_width = 0}\n',
         ["[camera] assumed_marker_width", "out of range"]),
        ('[[robots]]\nprogram = "bot.py"\ncamera = {assumed_marker_width = true}\n',
         ["[camera] assumed_marker_width", "boolean", 'or "true"']),
        ('[[robots]]\nprogram = "bot.py"\ncamera = {corner_noise = -0.1}\n', ["[camera] corner_noise", "out of range"]),
        ('[[robots]]\nprogram = "bot.py"\ncamera = {corner_nois = 1}\n', ["did you mean 'corner_noise'"]),
        ('[[robots]]\nprogram = "bot.py"\nstart = {jitter_xy = 2}\n', ["[start] jitter_xy", "out of range"]),
        ('[[robots]]\nprogram = "bot.py"\nstart = {jitter_heading = -1}\n', ["[start] jitter_heading", "out of range"]),
        ('[[robots]]\nprogram = "bot.py"\nstart = {jiter_heading = 1}\n', ["did you mean 'jitter_heading'"]),
        ('seed = 1\nmode = \n[[robots]]\nprogram = "bot.py"\n', ["line 2, column 8", "invalid TOML"]),
    ],
)
def test_match_errors_name_file_and_key(tmp_path, bot, text, needles, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "m.toml", text)
    msg = load_err(Path("m.toml"))
    assert msg.startswith("missing.toml: " if "missing.toml" in text else "m.toml: ")
    assert "\n" not in msg
    for needle in needles:
        assert needle in msg, (needle, msg)


def test_error_names_file_as_given(tmp_path, bot, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "sub" / "m.toml", '[[robots]]\nprogram = "../bot.py"\nconfig = "r.toml"\n')
    write(tmp_path / "sub" / "r.toml", "[drive]\nbase_sped = 1\n")
    with pytest.raises(ConfigError) as info:
        load_match("sub/m.toml")
    assert str(info.value) == "sub/r.toml: [drive] base_sped: unknown key; did you mean 'base_speed'?"
    with pytest.raises(ConfigError, match=r"^nothere\.toml: no such file"):
        load_match("nothere.toml")


def test_bad_toml_in_robot_file_has_line(tmp_path):
    r = write(tmp_path / "r.toml", "[body]\nmass = 1.0\nwidth = = 2\n")
    with pytest.raises(ConfigError, match=r"r\.toml: line 3, column \d+: invalid TOML"):
        load_robot_config(r)


def test_arena_errors(tmp_path, bot, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "m.toml", 'arena = "a.toml"\n[[robots]]\nprogram = "bot.py"\n')

    def arena_err(text: str) -> str:
        write(tmp_path / "a.toml", text)
        return load_err(Path("m.toml"))

    msg = arena_err("[[tokens]]\ncode = 42\nx = 2.95\ny = 0\n")  # 2.95 + 0.055 > 3
    assert msg.startswith("a.toml: [[tokens]] 1: x") and "not inside" in msg
    arena_err_ok = load_arena(write(tmp_path / "ok.toml", "[[tokens]]\ncode = 42\nx = 2.945\ny = 0\n"))
    assert arena_err_ok.tokens[0].x == 2.945  # exactly touching the wall is inside
    msg = arena_err("[[tokens]]\ncode = 42\nx = 0\ny = 0\n[[tokens]]\ncode = 42\nx = 1\ny = 0\n")
    assert msg.startswith("a.toml: [[tokens]] 2: code") and "[[tokens]] 1" in msg
    msg = arena_err("[[tokens]]\ncode = 54\nx = 0\ny = 0\n")
    assert msg.startswith("a.toml: [[tokens]] 1: code") and "32-53" in msg
    msg = arena_err("[[tokens]]\ncode = 33.0\nx = 0\ny = 0\n")
    assert "code" in msg and "float" in msg
    msg = arena_err("[[tokens]]\nx = 0\ny = 0\n")
    assert msg.startswith("a.toml: [[tokens]] 1: code: missing")
    msg = arena_err("size = 3.0\n")  # the built-in gold at 1.625 m no longer fits
    assert msg.startswith("a.toml: [[tokens]] 1") and "3 m arena" in msg
    msg = arena_err("token_sise = 0.1\n")
    assert msg == "a.toml: token_sise: unknown key; did you mean 'token_size'?"


def test_command_line_errors(tmp_path, bot):
    with pytest.raises(ConfigError, match="^command line: 5 programs"):
        match_from_programs(["bot.py"] * 5, tmp_path)
    with pytest.raises(ConfigError, match=r"^nope\.py: no such file"):
        match_from_programs(["bot.py", "nope.py"], tmp_path)
    m = match_from_programs(["bot.py"] * 4, tmp_path)
    assert [r.zone for r in m.robots] == [0, 1, 2, 3]
    assert all(r.program == "bot.py" for r in m.robots)


def test_with_overrides(tmp_path, bot):
    m = match_from_programs(["bot.py"], tmp_path)
    m2 = with_overrides(m, seed=7, duration=30)
    assert (m2.seed, m2.duration, m2.robots) == (7, 30.0, m.robots)
    assert with_overrides(m) == m
    with pytest.raises(ConfigError, match="seed"):
        with_overrides(m, seed=-1)
    with pytest.raises(ConfigError, match="duration"):
        with_overrides(m, duration=0)
    with pytest.raises(ConfigError, match="duration"):
        with_overrides(m, duration=math.inf)


# ------------------------------------------------------------------------------------------ to_dict / from_dict


def test_round_trip_and_no_absolute_paths(tmp_path):
    write(tmp_path / "progs" / "bot.py", "pass\n")
    write(tmp_path / "m" / "r.toml", "[camera]\nfov = 70\n[gpio.2]\nanalog = 3.3\n")
    write(tmp_path / "m" / "a.toml", "[[tokens]]\ncode = 36\nx = 0.5\ny = 0.25\nheading = 30\n")
    mpath = write(tmp_path / "m" / "match.toml",
                  f'seed = 42\nduration = 60\nmode = "comp"\narena = "a.toml"\n[cpu]\nloop = 3\n'
                  f'[[robots]]\nprogram = "../progs/bot.py"\nconfig = "r.toml"\nzone = 2\n'
                  f'[[robots]]\nprogram = "{(tmp_path / "progs" / "bot.py").as_posix()}"\nstart = {{x = 2}}\n')
    m = load_match(mpath)
    d = to_dict(m)
    text = json.dumps(d)
    # the match file's own text holds the absolute path the user wrote; nothing else may
    assert d["files"][0][0] == "match.toml" and str(tmp_path) in d["files"][0][1]
    assert str(tmp_path) not in json.dumps({k: v for k, v in d.items() if k != "files"})
    assert str(tmp_path) not in json.dumps(d["files"][1:])
    assert [p for p, _ in d["files"]] == ["match.toml", "a.toml", "r.toml"]
    assert d["warnings"][0].startswith("match.toml: [[robots]] 2: [start]")
    assert "base_dir" not in d
    assert d["robots"][0]["config"]["camera"]["forward"] == 0.2  # every value explicit
    assert d["robots"][0]["config"]["camera"]["fov"] is None
    back = from_dict(json.loads(text), m.base_dir)
    assert back == m
    assert back.robots[1].program_path.resolve() == (tmp_path / "progs" / "bot.py").resolve()
    assert back.robots[1].program == "../progs/bot.py"  # the absolute path was made relative
    assert m.warnings  # robot at x = 2 is outside its zone
    assert (m.seed, m.duration, m.mode, m.cpu.loop) == (42, 60.0, "comp", 3.0)


def test_from_dict_validates(tmp_path, bot):
    d = to_dict(match_from_programs(["bot.py"], tmp_path))
    bad = json.loads(json.dumps(d))
    bad["robots"][0]["zone"] = 7
    with pytest.raises(ConfigError, match=r"\[\[robots\]\] 1: zone"):
        from_dict(bad, tmp_path)
    bad = json.loads(json.dumps(d))
    bad["robots"][0]["config"]["drive"]["base_spead"] = 1
    with pytest.raises(ConfigError, match="did you mean 'base_speed'"):
        from_dict(bad, tmp_path)
    with pytest.raises(ConfigError):
        from_dict([], tmp_path)  # type: ignore[arg-type]
    # programs need not exist on disk for from_dict (a re-simulation reads them from the match file)
    d["robots"][0]["program"] = "gone.py"
    assert from_dict(d, tmp_path).robots[0].program_path == tmp_path / "gone.py"


# ------------------------------------------------------------------------------------------ fuzzing

KEYS = ["seed", "duration", "mode", "arena", "cpu", "robots", "program", "zone", "config", "start", "body",
        "drive", "camera", "gpio", "1", "2", "5", "x", "y", "heading", "width", "length", "height", "mass",
        "axle", "base_speed", "motor_noise", "forward", "pitch", "fov", "min_pixels", "pixel_noise",
        "motion_blur", "latency", "digital", "analog", "loop", "clock", "print", "api", "sleep", "size",
        "tokens", "code", "token_size", "zone_depth", "zone_width", "token_marker"]

scalars = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.sampled_from(["bot.py", "r.toml", "a.toml", "dev", "comp", "", "..", "nope.py", "a\0b"]),
    st.text(max_size=8),
    st.sampled_from([0, 1, 2, 3, 4, 32, 42, 53, 0.25, -3.0, 180.0, 1e300]),
)
keys = st.one_of(st.sampled_from(KEYS), st.text(min_size=1, max_size=6))
values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(keys, inner, max_size=5)),
    max_leaves=25,
)
section_keys = {
    "start": ["x", "y", "heading"], "body": ["width", "length", "height", "mass"],
    "drive": ["axle", "base_speed", "motor_noise"],
    "camera": ["height", "forward", "pitch", "fov", "min_pixels", "pixel_noise", "motion_blur", "latency"],
}
numbers = st.one_of(st.floats(-1e3, 1e3), st.integers(-5, 5), st.sampled_from([0, 0.1, 0.25, 0.5, 1.0, 2.9]))
robot_rows = st.fixed_dictionaries(
    {"program": st.sampled_from(["bot.py", "nope.py"])},
    optional={
        "zone": st.one_of(st.integers(-1, 4), scalars),
        "config": st.sampled_from(["r.toml", "a.toml", "bot.py", "none.toml"]),
        **{sec: st.dictionaries(st.sampled_from(ks + ["typo"]), st.one_of(numbers, scalars), max_size=4)
           for sec, ks in section_keys.items()},
        "gpio": st.dictionaries(st.sampled_from(["1", "2", "4", "9"]),
                                st.fixed_dictionaries({}, optional={"digital": st.booleans(),
                                                                    "analog": numbers}), max_size=3),
    },
)
shaped = st.fixed_dictionaries(
    {"robots": st.lists(robot_rows, max_size=5)},
    optional={
        "seed": st.one_of(st.integers(-3, 2**64), scalars), "duration": st.one_of(numbers, scalars),
        "mode": st.sampled_from(["dev", "comp", "race"]), "arena": st.sampled_from(["a.toml", "r.toml", "x"]),
        "cpu": st.dictionaries(st.sampled_from(["loop", "clock", "print", "api", "sleep", "lop"]), numbers),
    },
)
documents = st.one_of(st.dictionaries(keys, values, max_size=7), shaped)


def toml_value(v) -> str:
    """A tiny TOML emitter: everything inline, keys quoted."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + "}"


def toml_doc(d: dict) -> str:
    return "".join(f"{json.dumps(k)} = {toml_value(v)}\n" for k, v in d.items())


@settings(max_examples=300, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents, st.booleans())
def test_random_documents_only_raise_config_error(doc, garble):
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        write(base / "bot.py", "pass\n")
        write(base / "r.toml", "[body]\nmass = 2.0\n")
        write(base / "a.toml", "tokens = []\n")
        text = toml_doc(doc)
        if garble:
            text = text[: len(text) // 2] + "]=\n" + text[len(text) // 2:]
        path = write(base / "m.toml", text)
        for load in (load_match, load_robot_config, load_arena):
            try:
                result = load(path)
            except ConfigError as err:
                assert str(err).startswith(str(base) + os.sep) and "\n" not in str(err)
            else:
                if isinstance(result, MatchConfig):
                    assert from_dict(json.loads(json.dumps(to_dict(result))), result.base_dir) == result
        try:
            from_dict(doc, base)
        except ConfigError:
            pass


py_values = st.recursive(
    st.one_of(scalars, st.none(), st.just(Path("x"))),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.tuples(inner, inner),
                            st.dictionaries(st.one_of(keys, st.integers(-2, 5), st.none()), inner, max_size=5)),
    max_leaves=25,
)


@settings(max_examples=200, deadline=None, database=None)
@given(st.dictionaries(st.one_of(keys, st.integers(0, 5)), py_values, max_size=7), py_values)
def test_python_data_only_raises_config_error(doc, override):
    """from_dict and code-built overrides get Python objects, not TOML: still only ConfigError."""
    for call in (lambda: from_dict(doc, Path("/nonexistent")),
                 lambda: load_robot_config(None, doc),
                 lambda: load_robot_config(None, {"camera": override, "gpio": {1: override}})):
        try:
            call()
        except ConfigError as err:
            assert "\n" not in str(err)


def test_toml_emitter_round_trips():
    import tomllib

    doc = {"a": 1, "b": [1.5, -math.inf], "c": {"d": True, "e": "x\"y"}, "f": [{"g": 2}]}
    parsed = tomllib.loads(toml_doc(doc))
    assert parsed["a"] == 1 and parsed["b"] == [1.5, -math.inf] and parsed["c"] == {"d": True, "e": 'x"y'}
    assert parsed["f"] == [{"g": 2}]


def test_assumed_marker_width_and_the_2019_camera(tmp_path, bot):
    # A number of metres or "true"; the 2019 library's 0.1 by default (SPEC 4, 5); a round trip
    # through the match file's config keeps it.
    m = load_match(write(tmp_path / "m.toml",
                         '[[robots]]\nprogram = "bot.py"\ncamera = {assumed_marker_width = "true", corner_noise = 0}\n'
                         '[[robots]]\nprogram = "bot.py"\ncamera = {assumed_marker_width = 0.12}\n'
                         'start = {jitter_xy = 0, jitter_heading = 2}\n'
                         '[[robots]]\nprogram = "bot.py"\n'))
    exact, other, default = (r.config for r in m.robots)
    assert (exact.camera.assumed_marker_width, exact.camera.corner_noise) == ("true", 0.0)
    assert other.camera.assumed_marker_width == 0.12 and type(other.camera.assumed_marker_width) is float
    assert (other.start.jitter_xy, other.start.jitter_heading) == (0.0, 2.0)
    assert (default.camera.assumed_marker_width, default.camera.corner_noise) == (0.1, 0.3)
    assert from_dict(json.loads(json.dumps(to_dict(m))), m.base_dir) == m

