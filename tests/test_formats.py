"""Tests of the match file: writer -> reader round trip, Foxglove channels, determinism, crash safety,
damaged files and the JSON summary."""

from __future__ import annotations

import hashlib
import json
import math
import os
import random
import tracemalloc

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from robocon.formats import schema as S
from robocon.formats.reader import MatchFileError, read_match, read_match_bytes
from robocon.formats.records import BreakdownItem, Event, LogLine, Result, Scene, ScoreChange
from robocon.formats.summary import summarize
from robocon.formats.writer import MatchWriter

from conftest import decode_poses

STEP_NS = 15_625_000  # 1/64 s
TOKEN_CODES = list(range(32, 41)) + list(range(42, 54))  # the 21 tokens of the standard layout


def make_scene(n_tokens: int = 21) -> Scene:
    bodies = [{"kind": "robot", "ident": z, "length": 0.4, "width": 0.3, "height": 0.3} for z in range(4)]
    bodies += [{"kind": "token", "ident": c, "length": 0.11, "width": 0.11, "height": 0.11}
               for c in TOKEN_CODES[:n_tokens]]
    zones = [[-3.0, -1.0, -2.5, 1.0], [-1.0, 2.5, 1.0, 3.0], [2.5, -1.0, 3.0, 1.0], [-1.0, -3.0, 1.0, -2.5]]
    arena = {"size": 6.0, "zones": [{"zone": z, "rect": r, "colour": c}
                                    for z, (r, c) in enumerate(zip(zones, ["yellow", "green", "red", "blue"]))]}
    return Scene.from_json({"arena": arena, "bodies": bodies,
                            "robots": [{"zone": z, "program": f"robot{z}.py"} for z in range(4)]})


def trajectory(n_steps: int, n_bodies: int) -> np.ndarray:
    """Robots 0-2 move at every step; robot 3 changes at steps 1..200 only; body 4 (token 32) changes
    at steps 101..150 only; every other token stays put."""
    s = np.arange(n_steps, dtype=np.float64)
    p = np.zeros((n_steps, n_bodies, 3))
    for z in range(3):
        p[:, z, 0] = -2.5 + 0.003 * s + 0.1 * z
        p[:, z, 1] = 0.5 * np.sin(s / 40 + z)
        p[:, z, 2] = 0.011 * s - z
    h = np.minimum(s, 200)
    p[:, 3, 0], p[:, 3, 1], p[:, 3, 2] = 0.2, -2.5 + 0.004 * h, math.pi / 2 + 0.002 * h
    for b in range(4, n_bodies):
        p[:, b, 0], p[:, b, 1], p[:, b, 2] = -0.75 + 0.1 * b, 0.3 - 0.05 * b, 0.0
    if n_bodies > 4:
        p[:, 4, 0] += 0.002 * (np.clip(s, 100, 150) - 100)
    return p


def expected_pose_count(step: int) -> int:
    """Bodies in the /robocon/poses message of a non-keyframe step of trajectory()."""
    return 3 + (step <= 200) + (101 <= step <= 150)


INPUTS = {"version": "0.1.0", "seed": 7, "config": {"seed": 7, "duration": 180.0, "mode": "dev"},
          "files": {"match.toml": "seed = 7\n"}}
RESULT = {"status": "complete", "recorded_until": 180.0,
          "scores": {"0": 8, "1": 0, "2": 4, "3": 0},
          "breakdown": [{"code": 32, "team": 0, "points": 5, "for": "zone"},
                        {"code": 48, "team": 2, "points": 3, "for": "control"},
                        {"code": None, "team": 2, "points": 1, "for": "left zone"}],
          "robots": [{"zone": 0, "program": "robot0.py", "status": "finished", "error": None, "exit_code": 0},
                     {"zone": 1, "program": "robot1.py", "status": "crashed",
                      "error": {"type": "ZeroDivisionError", "message": "division by zero",
                                "file": "robot1.py", "line": 5, "traceback": "Traceback ..."}},
                     {"zone": 2, "program": "robot2.py", "status": "running", "error": None},
                     {"zone": 3, "program": "robot3.py", "status": "running", "error": None}],
          "abort": None}
CRASH = {"type": "ZeroDivisionError", "message": "division by zero", "file": "robot1.py", "line": 5,
         "traceback": "Traceback (most recent call last):\n  File \"robot1.py\", line 5\nZeroDivisionError"}


def digest(second: int) -> str:
    return hashlib.sha256(b"state %d" % second).hexdigest()


def write_match(path, n_steps=300, poses=None, scene=None, stop_after=None, result=RESULT,
                crash_step=90, finish_step=200, steps_per_second=64):
    """Write a synthetic match; returns (writer, expected) where expected holds what was written.
    stop_after: leave the writer open after that step (no result, no finish). A hash and a flush
    end every simulated second (steps_per_second steps), scores every quarter second."""
    sps = steps_per_second
    step_ns = 10**9 // sps
    scene = scene or make_scene()
    poses = trajectory(n_steps, len(scene.bodies)) if poses is None else poses
    exp = {"logs": [], "events": [], "scores": [], "hashes": [], "poses": poses.astype(np.float32)}
    w = MatchWriter(path)
    w.inputs(INPUTS)
    w.source(0, 0, "robot0.py", "import robot\nR = robot.Robot()\n")
    w.source(0, 1, "robot1.py", "import utils\nprint(1/0)\n")
    w.scene(scene)
    w.source(0, 1, "utils.py", "X = 1\n")

    def log(t, zone, stream, text, file, line):
        w.log(t, zone, stream, text, file, line)
        exp["logs"].append(LogLine(t, zone, stream, text, file, line))

    def event(t, zone, kind, **fields):
        w.event(t, zone, kind, **fields)
        exp["events"].append(Event(t, zone, kind, fields))

    for s in range(n_steps):
        t = s * step_ns
        w.poses(t, s, poses[s])
        if s == 0:
            for z in range(4):
                event(t, z, "started")
        if s % 10 == 3:
            log(t, s % 4, "stdout", f"step {s} ünïcode", f"robot{s % 4}.py", 10 + s % 7)
            event(t, s % 4, "motor", index=1 + s % 2, value=float(s % 200 - 100))
        if s == 40:
            log(t, 2, "stderr", "warning: low battery", None, None)
            log(t, 2, "stdout", "undecodable \udcff byte, tab\t and quote \" kept", "robot2.py", 3)
            event(t, None, "warning", message="robot 2 started outside its zone")
            event(t, 2, "gpio_write", pin=3, value=True)
            event(t, 2, "servo", index=np.int64(2), value=np.float64(-12.5))
        if s == crash_step:
            log(t, 1, "traceback", CRASH["traceback"], "robot1.py", 5)
            event(t, 1, "crashed", error=CRASH)
        if s == finish_step:
            event(t, 0, "finished", exit_code=0)
        if s % (sps // 4) == 0:
            sc = {0: s // 16, 1: 0, 2: s // 32, 3: -1}
            w.score(t, sc)
            exp["scores"].append((t, sc))
        if s % sps == 0 and s:
            w.state_hash(t, s // sps, digest(s // sps))
            exp["hashes"].append((t, s // sps, digest(s // sps)))
            w.flush()
        if stop_after is not None and s == stop_after:
            return w, exp
    if result is not None:
        w.result(n_steps * step_ns, Result.from_json(result))
    w.finish()
    return w, exp


def raw_messages(path, topic):
    with open(path, "rb") as f:
        return [(ch, m) for _, ch, m in make_reader(f).iter_messages(topics=[topic])]


@pytest.fixture(scope="module")
def match(tmp_path_factory):
    path = tmp_path_factory.mktemp("m") / "match.mcap"
    _, exp = write_match(path)
    return path, exp


# -- round trip ------------------------------------------------------------------------------------


def test_round_trip(match):
    path, exp = match
    log = read_match(path)
    assert log.complete and not log.truncated and log.notes == []
    assert log.inputs == INPUTS
    assert log.sources == {"robot0.py": "import robot\nR = robot.Robot()\n",
                           "robot1.py": "import utils\nprint(1/0)\n", "utils.py": "X = 1\n"}
    assert log.scene == make_scene()
    assert log.poses.dtype == np.float32 and log.poses.shape == (300, 25, 3)
    assert np.array_equal(log.poses, exp["poses"])  # exact, every step
    assert np.array_equal(log.pose_times, np.arange(300) * STEP_NS)
    assert np.array_equal(log.pose_steps, np.arange(300))
    assert log.logs == exp["logs"]
    assert log.logs[-1].stream == "stdout"
    assert LogLine(40 * STEP_NS, 2, "stderr", "warning: low battery", None, None) in log.logs
    assert log.events == exp["events"]
    assert Event(90 * STEP_NS, 1, "crashed", {"error": CRASH}) in log.events
    assert log.scores == exp["scores"] and log.scores[-1] == (288 * STEP_NS, {0: 18, 1: 0, 2: 9, 3: -1})
    assert log.hashes == exp["hashes"] and [h[1] for h in log.hashes] == [1, 2, 3, 4]
    assert log.result == Result.from_json(RESULT) and log.recorded_until == 180.0


def test_pose_messages_keyframes_and_changes(match):
    path, _ = match
    msgs = raw_messages(path, S.POSES)
    assert len(msgs) == 300
    for s, (ch, m) in enumerate(msgs):
        assert ch.message_encoding == "robocon.poses.v1"
        step, key, recs = decode_poses(m.data)
        assert step == s and m.log_time == m.publish_time == s * STEP_NS
        if s % 64 == 0:
            assert key and list(recs["i"]) == list(range(25))
            assert len(m.data) == 7 + 25 * 14
        else:
            assert not key and len(recs) == expected_pose_count(s)
            assert list(recs["i"][:3]) == [0, 1, 2]


def test_tf_thinned_and_correct(match):
    path, exp = match
    msgs = raw_messages(path, S.FOX_TF)
    steps = [m.log_time // STEP_NS for _, m in msgs]
    assert steps == list(range(0, 300, 4))  # robots 0-2 move all the time, so every 4th step
    heights = {f"robot{z}": 0.3 for z in range(4)} | {f"token{c}": 0.11 for c in TOKEN_CODES}
    names = [f"robot{z}" for z in range(4)] + [f"token{c}" for c in TOKEN_CODES]
    for ch, m in msgs:
        assert ch.message_encoding == "json"
        s = m.log_time // STEP_NS
        tfs = json.loads(m.data)["transforms"]
        children = [tf["child_frame_id"] for tf in tfs]
        if s % 64 == 0:
            assert children == names
        else:
            want = ["robot0", "robot1", "robot2"] + (["robot3"] if s <= 200 else []) + \
                   (["token32"] if 104 <= s <= 152 else [])
            assert children == want
        for tf in tfs:
            b = names.index(tf["child_frame_id"])
            x, y, th = exp["poses"][s, b].astype(np.float64)
            assert tf["parent_frame_id"] == "arena"
            assert tf["timestamp"] == {"sec": s // 64, "nsec": (s % 64) * STEP_NS}
            assert tf["translation"]["x"] == pytest.approx(x, abs=1e-6)
            assert tf["translation"]["y"] == pytest.approx(y, abs=1e-6)
            assert tf["translation"]["z"] == heights[tf["child_frame_id"]] / 2
            q = tf["rotation"]
            assert (q["x"], q["y"]) == (0, 0)
            assert q["z"] == pytest.approx(math.sin(th / 2), abs=2e-6)
            assert q["w"] == pytest.approx(math.cos(th / 2), abs=2e-6)


def test_foxglove_scene(match):
    path, _ = match
    [(ch, m)] = raw_messages(path, S.FOX_SCENE)
    assert m.log_time == 0
    update = json.loads(m.data)
    ents = {e["id"]: e for e in update["entities"]}
    assert len(ents) == 26 and update["deletions"] == []
    required = S.FOXGLOVE_SCENE_UPDATE_SCHEMA["properties"]["entities"]["items"]["required"]
    for e in ents.values():
        assert set(required) <= set(e)
    robot2 = ents["robot2"]
    assert robot2["frame_id"] == "robot2" and robot2["frame_locked"]
    [cube] = robot2["cubes"]
    assert cube["size"] == {"x": 0.4, "y": 0.3, "z": 0.3}
    assert cube["pose"]["position"] == {"x": 0.0, "y": 0.0, "z": 0.0}
    c = cube["color"]
    assert c["r"] > 0.7 and c["g"] < 0.3 and c["b"] < 0.3  # red
    yellow = ents["robot0"]["cubes"][0]["color"]
    assert yellow["r"] > 0.8 and yellow["g"] > 0.7 and yellow["b"] < 0.3
    assert ents["robot3"]["cubes"][0]["color"]["b"] > 0.8  # blue
    gold, ore = ents["token45"]["cubes"][0]["color"], ents["token32"]["cubes"][0]["color"]
    assert gold["r"] > gold["b"] + 0.5 and abs(ore["r"] - ore["b"]) < 0.1
    arena = ents["arena"]
    assert arena["frame_id"] == "arena"
    # floor + 4 walls + 4 zones; zone 0 is the 0.5 x 2 m strip on the west wall
    assert len(arena["cubes"]) == 9
    zone0 = [cu for cu in arena["cubes"] if cu["size"]["x"] == 0.5 and cu["size"]["y"] == 2.0
             and cu["pose"]["position"]["x"] < 0]
    assert len(zone0) == 1 and zone0[0]["pose"]["position"]["x"] == -2.75


def test_foxglove_zones_are_the_arenas_own(simulate):
    # An arena with 1.2 m x 0.8 m zones: Foxglove shows them as they are, not the standard ones.
    log, outcome = simulate({"bot.py": "import robot\nR = robot.Robot()\n"}, duration=1,
                            files={"small.toml": "zone_width = 1.2\nzone_depth = 0.8\n"},
                            extra='arena = "small.toml"')
    assert [z.rect for z in log.scene.arena.zones][:2] == [(-3.0, -0.6, -2.2, 0.6), (-0.6, 2.2, 0.6, 3.0)]
    [(_, m)] = raw_messages(outcome.path, S.FOX_SCENE)
    cubes = next(e for e in json.loads(m.data)["entities"] if e["id"] == "arena")["cubes"]
    zones = [(c["pose"]["position"]["x"], c["pose"]["position"]["y"], c["size"]["x"], c["size"]["y"])
             for c in cubes if c["size"]["z"] == 0.002]
    assert zones == [pytest.approx(z) for z in [(-2.6, 0.0, 0.8, 1.2), (0.0, 2.6, 1.2, 0.8),
                                                (2.6, 0.0, 0.8, 1.2), (0.0, -2.6, 1.2, 0.8)]]


def test_foxglove_log(match):
    path, _ = match
    msgs = raw_messages(path, S.FOX_LOG)
    by_text = {json.loads(m.data)["message"]: (json.loads(m.data), m.log_time) for _, m in msgs}
    info, t = by_text["step 3 ünïcode"]
    assert info == {"timestamp": {"sec": 0, "nsec": 3 * STEP_NS}, "level": 2, "message": "step 3 ünïcode",
                    "name": "robot3", "file": "robot3.py", "line": 13}
    warn, _ = by_text["warning: low battery"]
    assert (warn["level"], warn["name"], warn["file"], warn["line"]) == (3, "robot2", "", 0)
    err, t = by_text[CRASH["traceback"]]
    assert err["level"] == 4 and err["name"] == "robot1" and t == 90 * STEP_NS
    assert err["timestamp"] == {"sec": 1, "nsec": 26 * STEP_NS}


def test_channels_schemas_and_canonical_json(match):
    path, _ = match
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {ch.topic: ch for ch in summary.channels.values()}
        assert set(topics) == {spec.topic for spec in S.CHANNELS}
        for topic, ch in topics.items():
            sch = summary.schemas[ch.schema_id]
            if topic == S.POSES:
                assert ch.message_encoding == "robocon.poses.v1"
                continue
            assert ch.message_encoding == "json" and sch.encoding == "jsonschema"
            body = json.loads(sch.data)
            assert body["type"] == "object" and body["title"] == sch.name
        names = {t: summary.schemas[topics[t].schema_id].name for t in topics}
        assert names[S.FOX_LOG] == "foxglove.Log"
        assert names[S.FOX_TF] == "foxglove.FrameTransforms"
        assert names[S.FOX_SCENE] == "foxglove.SceneUpdate"
        for _, ch, m in reader.iter_messages():
            assert m.log_time == m.publish_time and m.log_time % STEP_NS == 0
            assert m.log_time <= 300 * STEP_NS
            if ch.message_encoding == "json" and ch.topic != S.FOX_TF:
                assert m.data == S.dumps(json.loads(m.data))
        assert summary.statistics.message_count > 300


def test_writer_rejects_misuse(tmp_path):
    w = MatchWriter(tmp_path / "x.mcap")
    w.inputs(INPUTS)
    with pytest.raises(ValueError):
        w.poses(0, 0, np.zeros((25, 3)))  # before scene
    w.scene(make_scene())
    with pytest.raises(ValueError):
        w.poses(0, 0, np.zeros((24, 3)))
    with pytest.raises(ValueError):
        w.poses(0, 0, np.zeros(3))
    with pytest.raises(ValueError):
        w.log(0, 0, "stdin", "x", None, None)
    w.finish()
    with pytest.raises(ValueError):
        w.score(0, {0: 1})


# -- determinism and crash safety -----------------------------------------------------------------


def test_identical_bytes(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "c").mkdir()
    write_match(tmp_path / "a" / "m.mcap")
    write_match(tmp_path / "b" / "m.mcap")
    p = trajectory(300, 25)
    p[150, 7, 1] += 1e-4  # one coordinate of one still token at one step
    write_match(tmp_path / "c" / "m.mcap", poses=p)
    a, b, c = ((tmp_path / d / "m.mcap").read_bytes() for d in "abc")
    assert a == b
    assert a != c
    assert b"/tmp" not in a and str(tmp_path).encode() not in a


def test_partial_then_rename(tmp_path):
    path = tmp_path / "match.mcap"
    path.write_bytes(b"older match")
    w, _ = write_match(path, stop_after=130)
    assert w.partial_path == tmp_path / "match.mcap.partial" and w.path == path
    assert w.partial_path.exists()
    assert path.read_bytes() == b"older match"
    # flushed at the last whole second: the partial file opens up to there even while still open
    mid = read_match(w.partial_path)
    assert mid.truncated and mid.recorded_until == 2.0 and len(mid.pose_times) == 129
    w.result(131 * STEP_NS, Result.from_json({**RESULT, "recorded_until": 131 / 64}))
    assert w.finish() == path
    assert not w.partial_path.exists()
    log = read_match(path)
    assert log.complete and len(log.pose_times) == 131


def test_close_partial_crash_path(tmp_path):
    path = tmp_path / "match.mcap"
    w, exp = write_match(path, stop_after=170)
    w.close_partial()
    w.close_partial()  # idempotent
    assert not path.exists() and w.partial_path.exists()
    log = read_match(w.partial_path)
    assert log.truncated and not log.complete and log.result is None
    # the last chunk (steps 129..170) is whole but ends mid-second: dropped back to 2 s
    assert log.recorded_until == 2.0 and log.notes[0] == "truncated after 2 s"
    assert len(log.pose_times) == 129 and np.array_equal(log.poses, exp["poses"][:129])
    assert log.hashes == exp["hashes"][:2]
    assert all(line.t_ns <= 2 * 10**9 for line in log.logs)
    assert log.logs == [ln for ln in exp["logs"] if ln.t_ns <= 2 * 10**9]
    summary = summarize(log)
    assert summary == {
        "seed": 7, "duration": 180.0, "scores": {"0": 8, "1": 0, "2": 4, "3": -1}, "breakdown": [],
        "robots": [{"zone": 0, "program": "robot0.py", "status": "running", "error": None},
                   {"zone": 1, "program": "robot1.py", "status": "crashed", "error": CRASH},
                   {"zone": 2, "program": "robot2.py", "status": "running", "error": None},
                   {"zone": 3, "program": "robot3.py", "status": "running", "error": None}],
        "recorded_until": 2.0, "complete": False, "status": "truncated"}


def test_close_partial_before_first_second(tmp_path):
    w, exp = write_match(tmp_path / "m.mcap", stop_after=30)
    w.close_partial()
    log = read_match(w.partial_path)
    assert log.truncated and log.recorded_until == 0.0 and log.notes[0] == "truncated after 0 s"
    assert log.inputs == INPUTS and log.scene == make_scene() and len(log.sources) == 3
    # only what was known at t=0 survives: the first keyframe and the start events
    assert np.array_equal(log.pose_times, [0]) and np.array_equal(log.poses, exp["poses"][:1])
    assert [e.kind for e in log.events] == ["started"] * 4 and log.logs == []
    assert summarize(log)["robots"][1]["status"] == "running"


# -- damaged files --------------------------------------------------------------------------------


def check_prefix(path, exp, n_bodies, sps=64, data=None):
    """A damaged file (at path, or its bytes in data) either refuses to open with a one-line
    MatchFileError, or opens truncated with exactly the poses of its whole seconds."""
    try:
        log = read_match(path) if data is None else read_match_bytes(data, str(path))
    except MatchFileError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)
        return None
    if not log.truncated:
        return log
    assert not log.complete
    if log.result is not None:
        # cut or damaged after the end of the data section: all the data is there, only the index
        # and footer are missing
        assert any("damaged" in note for note in log.notes)
        assert np.array_equal(log.poses, exp["poses"]) and log.hashes == exp["hashes"]
        return log
    assert log.result is None
    k = int(log.recorded_until)
    assert log.recorded_until == k
    assert [h[1] for h in log.hashes] == list(range(1, k + 1))
    if k:
        n = sps * k + 1
        assert len(log.pose_times) == n
    else:  # no whole second: what was known at t=0 at most
        n = len(log.pose_times)
        assert n <= 1
    assert log.poses.shape == (n, n_bodies, 3)
    assert np.array_equal(log.poses, exp["poses"][:n])
    assert log.logs == [line for line in exp["logs"] if line.t_ns <= k * 10**9]
    assert log.events == [e for e in exp["events"] if e.t_ns <= k * 10**9]
    assert log.notes[0] == f"truncated after {k} s"
    return log


def test_truncated_at_every_offset(tmp_path):
    # 3.25 s at 8 steps per second keeps the data small enough to cut at every byte; the summary,
    # mostly the channels' schemas again, is cut at every 7th.
    from mcap_doctor import whole_records

    scene = make_scene(n_tokens=1)
    src = tmp_path / "small.mcap"
    _, exp = write_match(src, n_steps=27, scene=scene, crash_step=12, finish_step=20, steps_per_second=8)
    data = src.read_bytes()
    (data_end,) = [offset for offset, opcode, _ in whole_records(data) if opcode == 0x0F]
    assert data_end < 20000 and len(data) < 53000
    refused, seen = 0, set()
    for size in [*range(data_end + 20), *range(data_end + 20, len(data), 7)]:
        log = check_prefix("cut.mcap", exp, 5, sps=8, data=data[:size])
        if log is None:
            refused += 1
        else:
            assert log.truncated
            seen.add(log.recorded_until)
    # nothing reaches the file before the first second's flush; a cut in the summary keeps all data
    assert refused > 0 and seen == {1.0, 2.0, 3.0, 180.0}
    assert read_match(src).complete


def test_truncated_big_file_sample(tmp_path, match):
    path, exp = match
    data = path.read_bytes()
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) == 5  # seconds 1-4 flushed, the rest at finish
    offsets = set(range(0, len(data), max(1, len(data) // 80)))
    for c in chunks:
        end = c.chunk_start_offset + c.chunk_length
        offsets |= {c.chunk_start_offset, end - 1, end, end + 1}
    cut = tmp_path / "cut.mcap"
    seen = set()
    for size in sorted(o for o in offsets if o < len(data)):
        cut.write_bytes(data[:size])
        log = check_prefix(cut, exp, 25)
        if log is not None:
            seen.add(log.recorded_until)
    assert {1.0, 2.0, 3.0, 4.0} <= seen


def test_bit_flipped_chunk(tmp_path, match):
    path, exp = match
    data = bytearray(path.read_bytes())
    with open(path, "rb") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[2]  # holds second 2..3
    bad = tmp_path / "flip.mcap"
    # a byte inside the compressed data, then the uncompressed-size field of the chunk record
    for pos in (chunk.chunk_start_offset + chunk.chunk_length // 2, chunk.chunk_start_offset + 9 + 16):
        flipped = bytearray(data)
        flipped[pos] ^= 0x10
        bad.write_bytes(bytes(flipped))
        log = check_prefix(bad, exp, 25)
        assert log is not None and log.truncated and log.recorded_until == 2.0
        assert any("damaged chunk" in note for note in log.notes)
        assert summarize(log)["complete"] is False


def test_random_bit_flips_never_crash(tmp_path, match):
    path, exp = match
    data = path.read_bytes()
    rng = random.Random(1)
    bad = tmp_path / "flip.mcap"
    for _ in range(150):
        flipped = bytearray(data)
        flipped[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        bad.write_bytes(bytes(flipped))
        check_prefix(bad, exp, 25)


def test_not_a_match_file(tmp_path):
    rng = random.Random(3)
    cases = {
        "random.mcap": bytes(rng.randrange(256) for _ in range(5000)),
        "empty.mcap": b"",
        "magic_only.mcap": b"\x89MCAP0\r\n",
        # a header record declaring an exabyte: must be refused without allocating it
        "huge.mcap": b"\x89MCAP0\r\n" + bytes([1]) + (2**60).to_bytes(8, "little") + b"\0" * 64,
        "text.mcap": b"seed = 7\n" * 100,
    }
    for name, data in cases.items():
        p = tmp_path / name
        p.write_bytes(data)
        tracemalloc.start()
        with pytest.raises(MatchFileError) as info:
            read_match(p)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak < 5_000_000, name
        msg = str(info.value)
        assert "\n" not in msg and msg.startswith(str(p) + ": ")
    with pytest.raises(MatchFileError, match="cannot read"):
        read_match(tmp_path / "missing.mcap")
    with pytest.raises(MatchFileError, match="cannot read"):
        read_match(tmp_path)
    # a valid MCAP file that is not a match
    other = tmp_path / "other.mcap"
    with open(other, "wb") as f:
        w = Writer(f)
        w.start()
        cid = w.register_channel("/chatter", "json", w.register_schema("x", "jsonschema", b"{}"))
        w.add_message(cid, 0, b"{}", 0)
        w.finish()
    with pytest.raises(MatchFileError, match="no /robocon/inputs"):
        read_match(other)


# -- summary --------------------------------------------------------------------------------------


def test_summary_complete(match):
    path, _ = match
    assert summarize(read_match(path)) == {
        "seed": 7, "duration": 180.0, "scores": {"0": 8, "1": 0, "2": 4, "3": 0},
        "breakdown": RESULT["breakdown"], "robots": RESULT["robots"], "status": "complete"}


def test_summary_interrupted_and_aborted(tmp_path):
    abort = {"zone": 2, "file": "robot2.py", "line": 9, "message": "turn exceeded 10 s of wall clock"}
    partial_scores = {"2": 1}  # teams missing from a result still appear, with 0
    for status, extra in (("interrupted", {}), ("aborted", {"abort": abort})):
        path = tmp_path / f"{status}.mcap"
        write_match(path, n_steps=100, result={**RESULT, "status": status, "recorded_until": 99 / 64,
                                               "scores": partial_scores, **extra})
        log = read_match(path)
        assert not log.truncated and not log.complete and log.recorded_until == 99 / 64
        want = {"seed": 7, "duration": 180.0, "scores": {"0": 0, "1": 0, "2": 1, "3": 0},
                "breakdown": RESULT["breakdown"], "robots": RESULT["robots"],
                "recorded_until": 99 / 64, "complete": False, "status": status}
        if extra:
            want["abort"] = abort
        assert summarize(log) == want


def test_summary_finished_robot_from_events(tmp_path):
    path = tmp_path / "m.mcap"
    w, _ = write_match(path, n_steps=300, stop_after=260)
    w.close_partial()
    log = read_match(w.partial_path)
    assert log.recorded_until == 4.0
    robots = summarize(log)["robots"]
    assert robots[0] == {"zone": 0, "program": "robot0.py", "status": "finished", "error": None,
                         "exit_code": 0}
    assert robots[1]["status"] == "crashed" and robots[1]["error"]["line"] == 5


# -- size and speed of a full match ----------------------------------------------------------------


def test_full_match_size(tmp_path):
    n_steps = 11520
    scene = make_scene()
    s = np.arange(n_steps, dtype=np.float64)[:, None]
    poses = trajectory(1, 25).repeat(n_steps, axis=0)
    zones = np.arange(4)
    poses[:, :4, 0] = 2.0 * np.sin(s / 300 + zones)  # all four robots drive at every step
    poses[:, :4, 1] = 2.0 * np.cos(s / 410 + zones)
    poses[:, :4, 2] = s / 90 + zones
    path = tmp_path / "full.mcap"
    w = MatchWriter(path)
    w.inputs(INPUTS)
    w.scene(scene)
    for step in range(n_steps):
        t = step * STEP_NS
        w.poses(t, step, poses[step])
        if step % 16 == 0:
            w.score(t, {0: 1, 1: 2, 2: 3, 3: 4})
        if step % 64 == 0 and step:
            w.state_hash(t, step // 64, digest(step // 64))
            w.flush()
    w.result(n_steps * STEP_NS, Result.from_json(RESULT))
    w.finish()
    size = os.path.getsize(path)
    assert size < 1_500_000
    log = read_match(path)
    assert log.complete and np.array_equal(log.poses, poses.astype(np.float32))
    assert [h[1] for h in log.hashes] == list(range(1, 180))


def test_essentials_only_read(tmp_path):
    from robocon import examples
    from robocon.engine.config import load_match, with_overrides
    from robocon.engine.match import run_match
    from robocon.formats.reader import read_match_bytes

    match = with_overrides(load_match(examples.path("demo.toml")), duration=3)
    data = run_match(match, tmp_path / "m.mcap").path.read_bytes()
    full, light = read_match_bytes(data), read_match_bytes(data, essentials_only=True)
    assert (light.inputs, light.sources, light.scene, light.hashes, light.result) == (
        full.inputs, full.sources, full.scene, full.hashes, full.result)
    assert len(full.hashes) == 3 and len(full.logs) > 0 and len(full.pose_times) == 3 * 64 + 1
    assert (light.logs, light.events, light.scores, light.other, len(light.pose_times)) == ([], [], [], {}, 0)


# -- the edges of the pose stream -------------------------------------------------------------------

TWO_BODIES = Scene.from_json({
    "arena": {"size": 6.0},
    "bodies": [{"kind": "robot", "ident": 0, "length": 0.4, "width": 0.3, "height": 0.3},
               {"kind": "token", "ident": 32, "length": 0.11, "width": 0.11, "height": 0.11}],
    "robots": [{"zone": 0, "program": "robot0.py"}]})


def test_a_body_that_only_turns_is_written(tmp_path):
    """Catches pose change detection that ignores the heading: a robot turning on the spot (x and
    y unchanged) must be in every change message and every /tf message while it turns."""
    path = tmp_path / "turn.mcap"
    w = MatchWriter(path)
    w.inputs(INPUTS)
    w.scene(TWO_BODIES)
    headings = [0.0, 0.25, 0.25, 0.5, 1.5]        # exact in float32; steps 0 .. 4
    for step, theta in enumerate(headings):
        w.poses(step * STEP_NS, step, np.array([[-2.75, 0.0, theta], [0.0, 0.0, 0.0]]))
    w.finish()
    changed = [list(decode_poses(m.data)[2]["i"]) for _, m in raw_messages(path, S.POSES)]
    # Step 0 is a keyframe (both bodies); then only the robot, and only when it turned.
    assert changed == [[0, 1], [0], [], [0], [0]]
    log = read_match(path)
    assert log.poses[:, 0, 2].tolist() == headings
    assert log.poses[:, 0, :2].tolist() == [[-2.75, 0.0]] * 5
    # /tf every 4 steps: at step 4 the robot alone has turned since step 0, to 1.5 rad.
    _, (_, m4) = raw_messages(path, S.FOX_TF)
    (tf,) = json.loads(m4.data)["transforms"]
    assert tf["child_frame_id"] == "robot0"
    assert tf["rotation"]["z"] == pytest.approx(math.sin(0.75), abs=1e-6)


def test_poses_held_past_a_second_and_stillness(tmp_path):
    """Catches pose encoding that depends on when the writer flushes, or loses a step held past
    a second: the same 300 steps written with a flush every second and with none until the end
    give the same pose and /tf messages; while nothing moves (steps 100-139) a pose message
    names no body and no /tf is written, except the whole ones at steps 128 (a keyframe)."""
    s = np.arange(300, dtype=np.float64)[:, None]
    poses = np.stack([-2.5 + 0.003 * s + [0.0, 1.0], 0.5 * np.sin(s / 40 + [0.0, 1.0]), 0.011 * s - [0.0, 1.0]],
                     axis=2)                         # (300 steps, 2 bodies, 3), both moving
    poses[100:140] = poses[99]
    messages = []
    for flush_every in (64, None):
        path = tmp_path / f"held-{flush_every}.mcap"
        w = MatchWriter(path)
        w.inputs(INPUTS)
        w.scene(TWO_BODIES)
        for step in range(300):
            w.poses(step * STEP_NS, step, poses[step])
            if flush_every and step % flush_every == 0:
                w.flush()
        w.finish()
        messages.append([(ch.topic, m.log_time, m.data) for ch, m in raw_messages(path, S.POSES)
                         + raw_messages(path, S.FOX_TF)])
        assert np.array_equal(read_match(path).poses, poses.astype(np.float32))
    assert messages[0] == messages[1]
    still = {t // STEP_NS: decode_poses(data)[2] for topic, t, data in messages[0]
             if topic == S.POSES and 100 <= t // STEP_NS < 140}
    assert [s for s, recs in still.items() if len(recs)] == [128]   # the keyframe
    tf_steps = [t // STEP_NS for topic, t, _ in messages[0] if topic == S.FOX_TF]
    # Step 100 is where step 99 was, but not where the /tf of step 96 put it.
    assert [s for s in tf_steps if 100 <= s < 140] == [100, 128]
    assert len(tf_steps) == 300 // 4 - 8


def test_pose_record_naming_one_past_the_last_body(tmp_path):
    """Catches an off-by-one in the reader's body-index check: index len(bodies) must be dropped
    with a note (not crash with IndexError), and index len(bodies) - 1 must still be read."""
    path = tmp_path / "edge.mcap"
    w = MatchWriter(path)
    w.inputs(INPUTS)
    w.scene(TWO_BODIES)

    def records(*rows):
        out = np.zeros(len(rows), S.POSE_RECORD)
        for k, (i, pose) in enumerate(rows):
            out[k] = (i, pose)
        return out

    w.raw(S.POSES, 0, S.encode_poses(0, True, records((0, (-2.75, 0.0, 0.0)), (1, (0.0, 0.0, 0.0)))))
    # Step 1 moves body 1, the last one, and names body 2, which does not exist.
    w.raw(S.POSES, STEP_NS, S.encode_poses(1, False, records((1, (0.5, 0.25, 1.0)), (2, (9.0, 9.0, 9.0)))))
    w.result(STEP_NS, Result.from_json(RESULT))
    w.finish()
    log = read_match(path)
    assert log.poses.shape == (2, 2, 3)
    assert log.poses[1].tolist() == [[-2.75, 0.0, 0.0], [0.5, 0.25, 1.0]]
    (note,) = log.notes
    assert note.startswith("1 pose records") and "beyond the 2 bodies" in note


def test_score_changes_round_trip_and_old_files_have_none(tmp_path):
    """A /robocon/score_change record comes back as written (the reasons as words of the file, a
    change giving points to two teams), a malformed one is skipped with a note, and a file
    without the channel (written before it existed) reads with no changes."""
    path = tmp_path / "changes.mcap"
    w = MatchWriter(path)
    w.inputs(INPUTS)
    w.scene(TWO_BODIES)
    w.poses(0, 0, np.zeros((2, 3)))
    took = ScoreChange(16 * STEP_NS, 48, BreakdownItem(48, 0, -2, "zone"), BreakdownItem(48, 2, 3, "control"),
                       ("left zone", "control gained"), None, 0, (2,), ())
    left = ScoreChange(16 * STEP_NS, None, None, BreakdownItem(None, 2, 1, "left zone"), ("left-zone point",))
    w.score(16 * STEP_NS, {0: 0, 1: 0, 2: 4, 3: 0})
    w.score_change(took)
    w.score_change(left)
    w.write_json(S.SCORE_CHANGE, 16 * STEP_NS, {"code": "48", "before": None, "after": None})
    w.finish()
    (first, _), _, _ = raw_messages(path, S.SCORE_CHANGE)
    assert first.topic == "/robocon/score_change"
    log = read_match(path)
    assert log.score_changes == [took, left]
    assert [c.deltas() for c in log.score_changes] == [{0: 2, 2: 3}, {2: 1}]
    assert log.score_changes[0].why == ("left zone", "control gained")
    assert "1 messages could not be decoded and were skipped" in log.notes
    # A file of an earlier version: no such channel at all.
    old = tmp_path / "old.mcap"
    w = MatchWriter(old)
    w._channels.pop(S.SCORE_CHANGE)
    w.inputs(INPUTS)
    w.scene(TWO_BODIES)
    w.poses(0, 0, np.zeros((2, 3)))
    w.finish()
    assert read_match(old).score_changes == []
