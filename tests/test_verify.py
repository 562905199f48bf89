"""Tests of `verify`: re-simulating a match from its file alone and locating what differs.

The fixture match (5 s, seed 3) keeps its programs one folder up from the match file, so every
source path starts with "../":
  robot 0 driver.py: imports moves.py (SPEED = 40), waits 2.2 s, drives at 40 % for 1 s, turns 1 s,
    stops and looks (R.see() at 4.2 s);
  robot 1 printer.py: prints "tick i" every 0.5 s (line i+1 at about i * 0.5 s), then a partial line;
  robot 2 crasher.py: drives at 30 %, divides by zero at 1.5 s.
Tampered copies are made by re-writing the recorded messages, in file order, with MatchWriter.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

import robocon
from robocon import examples
from robocon.engine.config import load_match, with_overrides
from robocon.engine.match import run_match
from robocon.verify import verify
from robocon.formats import schema as S
from robocon.formats.reader import MatchFileError, read_match, read_match_bytes
from robocon.formats.records import Abort, Scene
from robocon.formats.writer import MatchWriter
from test_fuzz_reader import messages as fuzz_messages, mutate
from conftest import decode_poses, see_records

STEP_NS = 15_625_000

DRIVER = """\
import time
import robot
from moves import forward, SPEED
R = robot.Robot()
time.sleep(2.2)
forward(R, SPEED)
time.sleep(1.0)
R.motors[1] = -SPEED
print("turning", R.zone)
time.sleep(1.0)
R.motors.stop()
print("sees", sorted(m.info.code for m in R.see()))
"""
MOVES = """\
SPEED = 40
def forward(R, power):
    R.motors[1] = power
    R.motors[2] = power
"""
PRINTER = """\
import time
from robot import *
R = Robot()
for i in range(8):
    print(f"tick {i}")
    time.sleep(0.5)
print("partial", end="")
"""
CRASHER = """\
import time
import robot
R = robot.Robot()
R.motors[1] = R.motors[2] = 30
time.sleep(1.5)
print(1 / 0)
"""
MATCH = """\
seed = 3
duration = 5
[[robots]]
program = "../programs/driver.py"
[[robots]]
program = "../programs/printer.py"
[[robots]]
program = "../programs/crasher.py"
"""


def make_team(root: Path, programs: dict | None = None, match: str = MATCH) -> Path:
    """root/programs/* and root/matches/match.toml; returns the match file's path."""
    (root / "programs").mkdir(parents=True)
    (root / "matches").mkdir()
    files = programs or {"driver.py": DRIVER, "moves.py": MOVES, "printer.py": PRINTER, "crasher.py": CRASHER}
    for name, text in files.items():
        (root / "programs" / name).write_text(text)
    (root / "matches" / "match.toml").write_text(match)
    return root / "matches" / "match.toml"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    root = tmp_path_factory.mktemp("team")
    match_path = make_team(root)
    outcome = run_match(load_match(match_path), root / "matches" / "match.mcap")
    return outcome.path


def messages(path):
    """(topic, log_time, payload) of every message, in file order."""
    return fuzz_messages(Path(path).read_bytes())


def rewrite(src, dst, edit=None):
    """Copy a match file message by message (chunks as recorded: one for what is written before
    the match starts, then one per second), passing each through edit(topic, t_ns, payload)."""
    Path(f"{dst}.partial").unlink(missing_ok=True)    # left by an earlier example whose edit raised
    w = MatchWriter(dst)
    for topic, t, payload in messages(src):
        if edit is not None:
            payload = edit(topic, t, payload)
        if topic == S.SCENE:
            w.scene(Scene.from_json(json.loads(payload)))
        elif topic != S.FOX_SCENE:  # scene() writes it
            w.raw(topic, t, payload)
        if topic == S.HASH or (topic == S.FOX_TF and t == 0):
            w.flush()
    return w.finish()


def edit_json(topic, match, change):
    """An edit that applies change(obj) to the JSON messages on `topic` for which match(t, obj)."""
    def edit(t_topic, t, payload):
        if t_topic != topic:
            return payload
        obj = json.loads(payload)
        if not match(t, obj):
            return payload
        change(obj)
        return S.dumps(obj)
    return edit


def body_index(log, kind, ident):
    return next(i for i, b in enumerate(log.scene.bodies) if (b.kind, b.ident) == (kind, ident))


# -- identical -------------------------------------------------------------------------------------


def test_fresh_recording_is_identical(recorded):
    log = read_match(recorded)
    # the match exercises what verify must reproduce: a helper module, prints, a crash
    assert set(log.sources) == {"../programs/driver.py", "../programs/moves.py", "../programs/printer.py",
                                "../programs/crasher.py"}
    assert [l.text for l in log.logs if l.zone == 1][:2] == ["tick 0", "tick 1"]
    assert [r["status"] for r in log.result.to_json()["robots"]] == ["finished", "finished", "crashed"]
    v = verify(recorded)
    assert v.identical and v.first_second is None and v.differences == [] and not v.version_mismatch
    assert v.message == f"{recorded}: identical: re-simulated from the file's own inputs alone, every record matches"


def test_uses_nothing_from_the_disk(recorded, tmp_path):
    # the match file sent elsewhere; the programs deleted, then replaced by different ones
    copy = tmp_path / "sent.mcap"
    shutil.copy(recorded, copy)
    programs = recorded.parent.parent / "programs"
    saved = {p.name: p.read_text() for p in programs.iterdir()}
    shutil.rmtree(programs)
    try:
        assert verify(copy).identical
        programs.mkdir()
        for name in saved:
            (programs / name).write_text("import robot\nR = robot.Robot()\nR.motors[1] = 100\n1/0\n")
        assert verify(copy).identical
        assert verify(recorded).identical
    finally:
        shutil.rmtree(programs, ignore_errors=True)
        programs.mkdir()
        for name, text in saved.items():
            (programs / name).write_text(text)


def test_rewritten_copy_is_byte_identical(recorded, tmp_path):
    # the tampering below relies on rewrite() changing nothing but the edit
    copy = rewrite(recorded, tmp_path / "copy.mcap")
    assert copy.read_bytes() == recorded.read_bytes()


def test_recorded_by_the_command_line(tmp_path):
    # `robocon record` simulates in a supervised child process from the round-tripped config
    match_path = make_team(tmp_path / "team")
    out = tmp_path / "cli.mcap"
    subprocess.run([sys.executable, "-m", "robocon", "record", "--match", str(match_path), "-o", str(out), "-q"],
                   check=True, timeout=120, capture_output=True, cwd=tmp_path)
    v = verify(out)
    assert v.identical, v.message


def test_missing_program_source_is_stated(recorded, tmp_path):
    drop = rewrite(recorded, tmp_path / "nosrc.mcap", edit_json(
        S.SOURCE, lambda t, o: o["path"] == "../programs/printer.py", lambda o: o.update(path="../programs/other.py")))
    v = verify(drop)
    assert not v.identical
    assert "holds no source for ../programs/printer.py" in v.message
    assert "robot 1's events" in "\n".join(v.differences)  # it crashes at once instead of printing


def test_demo_excerpt_is_identical(tmp_path):
    match = with_overrides(load_match(examples.path("demo.toml")), duration=8)
    outcome = run_match(match, tmp_path / "demo.mcap")
    assert len(read_match(outcome.path).sources) >= 4
    assert verify(outcome.path).identical


def test_source_with_a_coding_declaration(tmp_path):
    # a latin-1 program: its text is embedded decoded, and must decode to the same text again
    (tmp_path / "old.py").write_bytes("# -*- coding: latin-1 -*-\nimport robot\nR = robot.Robot()\n"
                                      "print('caf\u00e9 cr\u00e8me')\n".encode("latin-1"))
    from robocon.engine.config import match_from_programs

    match = with_overrides(match_from_programs(["old.py"], tmp_path), duration=2)
    outcome = run_match(match, tmp_path / "m.mcap")
    assert [l.text for l in read_match(outcome.path).logs] == ["caf\u00e9 cr\u00e8me"]
    assert verify(outcome.path).identical


# -- tampered files --------------------------------------------------------------------------------


def test_tampered_robot_pose(recorded, tmp_path):
    log = read_match(recorded)
    i = body_index(log, "robot", 0)
    # step 200 (3.125 s) is no keyframe; robot 0 is driving then, so the step carries its pose
    assert not np.array_equal(log.poses[200, i], log.poses[199, i])

    def edit(topic, t, payload):
        if topic != S.POSES or t != 200 * STEP_NS:
            return payload
        step, keyframe, recs = decode_poses(payload)
        recs = recs.copy()
        recs["p"][recs["i"] == i, 0] += 0.01
        return S.encode_poses(step, keyframe, recs)

    v = verify(rewrite(recorded, tmp_path / "pose.mcap", edit))
    assert not v.identical and v.first_second == 4  # 3.125 s lies in second 4 (3-4 s)
    assert len(v.differences) == 1  # only the pose: the hashes and everything else are the recorded ones
    d = v.differences[0]
    assert d.startswith("3.125 s: robot 0 first differs at step 200") and "10.0 mm apart" in d
    x = float(log.poses[200, i, 0])
    assert f"recorded (x {x + 0.01:.5f} m" in d and f"re-simulated (x {x:.5f} m" in d
    assert "second 4" in v.message and "robot 0" in v.message


def test_tampered_token_pose(recorded, tmp_path):
    log = read_match(recorded)
    j = body_index(log, "token", 45)
    # token 45 never moves: it is written only in keyframes (every 64 steps), so a change to the
    # keyframe of step 192 (3.0 s) holds until the next keyframe
    assert np.all(log.poses[:, j] == log.poses[0, j])

    def edit(topic, t, payload):
        if topic != S.POSES or t != 192 * STEP_NS:
            return payload
        step, keyframe, recs = decode_poses(payload)
        assert keyframe
        recs = recs.copy()
        recs["p"][j, 1] += 0.02
        return S.encode_poses(step, keyframe, recs)

    v = verify(rewrite(recorded, tmp_path / "token.mcap", edit))
    assert not v.identical and v.first_second == 3
    assert len(v.differences) == 1
    assert v.differences[0].startswith("3.000 s: token 45 first differs at step 192")
    assert "20.0 mm apart" in v.differences[0]


def test_tampered_print(recorded, tmp_path):
    edit = edit_json(S.FOX_LOG, lambda t, o: o["message"] == "tick 2", lambda o: o.update(message="tock 2"))
    v = verify(rewrite(recorded, tmp_path / "print.mcap", edit))
    # "tick 2" is robot 1's third line, printed just after 1.0 s: second 2
    assert not v.identical and v.first_second == 2
    assert v.differences == ["1.000 s: robot 1's output differs at line 3: recorded stdout 'tock 2' "
                             "(../programs/printer.py:5), re-simulated stdout 'tick 2' (../programs/printer.py:5)"]
    assert "second 2 (1-2 s)" in v.message and "robot 1's output" in v.message


def test_tampered_score(recorded, tmp_path):
    edit = edit_json(S.SCORE, lambda t, o: t == 4 * 10**9, lambda o: o["scores"].update({"0": 99}))
    v = verify(rewrite(recorded, tmp_path / "score.mcap", edit))
    assert not v.identical and v.first_second == 4
    assert len(v.differences) == 1 and v.differences[0].startswith("4.000 s: score at 4.000 s: recorded {0: 99")


def test_tampered_see_record(recorded, tmp_path):
    # robot 0 looks once, at 4.2 s, from its zone: wall marker 4 is too small to be returned
    log = read_match(recorded)
    [(t, see)] = see_records(log)
    assert t == see["t_capture"] and see["zone"] == 0 and see["rejected"][0]["code"] == 4
    assert see["rejected"][0]["reason"] == "too small"

    def change(o):
        o["rejected"][0]["reason"] = "occluded"
    v = verify(rewrite(recorded, tmp_path / "see.mcap", edit_json(S.SEE, lambda t, o: True, change)))
    assert not v.identical and v.first_second == 5
    assert v.differences == [f"{t / 1e9:.3f} s: robot 0's /robocon/see record 1: rejected[0].reason: "
                             "recorded 'occluded', re-simulated 'too small'"]


def test_tampered_result(recorded, tmp_path):
    edit = edit_json(S.RESULT, lambda t, o: True, lambda o: o["scores"].update({"2": 7}))
    v = verify(rewrite(recorded, tmp_path / "result.mcap", edit))
    assert not v.identical and v.first_second == 5  # the result, at the end of the 5 s match
    assert v.differences == ["5.000 s: result.scores.2: recorded 7, re-simulated 0"]


def test_tampered_program_source(recorded, tmp_path):
    # the embedded helper says SPEED = 70: the re-simulation runs that, and robot 0 drives faster
    # from 2.2 s; nothing else differs in the file (its motor events still say 40)
    edit = edit_json(S.SOURCE, lambda t, o: o["path"] == "../programs/moves.py",
                     lambda o: o.update(text=o["text"].replace("SPEED = 40", "SPEED = 70")))
    v = verify(rewrite(recorded, tmp_path / "source.mcap", edit))
    assert not v.identical and v.first_second == 3
    text = "\n".join(v.differences)
    assert "robot 0's events differ at event 3: motor value: recorded 40, re-simulated 70" in text
    # the motors change in the turn of step 141 (2.2 s + API costs < 141/64 s); pymunk moves a body
    # with the velocity it had before a step, so the pose first differs one step later
    assert "robot 0 first differs at step 142" in text
    assert "state hash of second 3 differs" in text
    assert "robot 1" not in text and "robot 2" not in text  # the other robots are unaffected
    first = v.differences[0]
    assert first.startswith("2.200 s: robot 0's events")


def test_other_version_is_stated(recorded, tmp_path):
    edit = edit_json(S.INPUTS, lambda t, o: True, lambda o: o.update(version="0.0.1"))
    v = verify(rewrite(recorded, tmp_path / "old.mcap", edit))
    assert v.version_mismatch and v.identical
    assert f"recorded with robocon 0.0.1, this is robocon {robocon.__version__}" in v.message
    assert "may differ" in v.message and "apart from the version" in v.message
    # still compared: a tampered print in an old file is found as well
    tamper = edit_json(S.FOX_LOG, lambda t, o: o["message"] == "tick 5", lambda o: o.update(message="x"))
    v = verify(rewrite(tmp_path / "old.mcap", tmp_path / "old2.mcap", tamper))
    assert v.version_mismatch and not v.identical and v.first_second == 3
    assert "0.0.1" in v.message and "robot 1's output differs at line 6" in v.differences[0]


def test_other_runtime_is_stated_before_the_re_simulation(recorded, tmp_path, monkeypatch):
    # Recorded under Python 3.13 and another fissix (sum() of floats changed in 3.12): said at
    # once, before the re-simulation starts, and not counted as a difference of the inputs.
    from robocon import supervisor
    from robocon.engine.match import runtime_versions

    here = runtime_versions()
    edit = edit_json(S.INPUTS, lambda t, o: True,
                     lambda o: o["runtime"].update(python="3.13.1", fissix="25.1"))
    other = rewrite(recorded, tmp_path / "py313.mcap", edit)
    notes, simulated_after = [], []
    real_record = supervisor.record

    def record_spy(*args, **kwargs):  # the re-simulation
        simulated_after.append(list(notes))
        return real_record(*args, **kwargs)

    monkeypatch.setattr(supervisor, "record", record_spy)
    v = verify(other, on_note=notes.append)
    line = (f"{other}: recorded under Python 3.13.1, fissix 25.1; this is Python {here['python']}, "
            f"fissix {here['fissix']}: the numbers may differ in the last digits, and the re-simulation with them")
    assert notes == [line] and simulated_after == [[line]]
    assert v.identical and v.message.splitlines()[0] == line
    assert "apart from the runtime's versions" in v.message
    # the same runtime: no note
    notes.clear()
    assert verify(recorded, on_note=notes.append).identical and notes == []


def test_another_fissix_alone_is_stated_as_another_runtime(recorded, tmp_path):
    # fissix translates Python 2 programs: a file recorded under another fissix is named as such,
    # like another Python or numpy, even when nothing else of the runtime differs.
    from robocon.engine.match import runtime_versions

    here = runtime_versions()
    other = rewrite(recorded, tmp_path / "fissix.mcap",
                    edit_json(S.INPUTS, lambda t, o: True, lambda o: o["runtime"].update(fissix="25.1")))
    notes = []
    v = verify(other, on_note=notes.append)
    assert notes == [f"{other}: recorded under fissix 25.1; this is fissix {here['fissix']}: the numbers may "
                     "differ in the last digits, and the re-simulation with them"]
    assert v.identical and "apart from the runtime's versions" in v.message


def test_other_version_that_cannot_run(recorded, tmp_path):
    def change(o):
        o["version"] = "9.0"
        o["config"]["robots"][0]["config"]["drive"]["gears"] = 3  # a key this version does not know
    v = verify(rewrite(recorded, tmp_path / "future.mcap", edit_json(S.INPUTS, lambda t, o: True, change)))
    assert v.version_mismatch and not v.identical
    assert "recorded with robocon 9.0" in v.message and "cannot re-simulate" in v.message
    assert "gears" in v.message


# -- files that end early --------------------------------------------------------------------------


def test_interrupted_recording(tmp_path):
    match = load_match(make_team(tmp_path / "team"))
    calls = iter(range(10**6))
    outcome = run_match(match, tmp_path / "int.mcap", should_stop=lambda: next(calls) >= 150)
    assert outcome.result.status == "interrupted" and outcome.result.recorded_until == 150 / 64
    v = verify(outcome.path)
    assert v.identical
    assert "interrupted at 2.344 s" in v.message and "compared up to 2.344 s" in v.message
    # the span is compared: a print inside it is checked
    edit = edit_json(S.FOX_LOG, lambda t, o: o["message"] == "tick 3", lambda o: o.update(message="x"))
    v = verify(rewrite(outcome.path, tmp_path / "int2.mcap", edit))
    assert not v.identical and v.first_second == 2 and "robot 1's output differs at line 4" in v.differences[0]


def chunk_ends(path):
    with open(path, "rb") as f:
        return [c.chunk_start_offset + c.chunk_length for c in make_reader(f).get_summary().chunk_indexes]


def test_truncated_file(recorded, tmp_path):
    data = recorded.read_bytes()
    ends = chunk_ends(recorded)
    # cut through the chunk after second 3: what a kill in the middle of second 4 leaves (chunk 0
    # holds what is written before the match starts, chunk k second k)
    cut = tmp_path / "cut.mcap.partial"
    cut.write_bytes(data[: ends[3] + (ends[4] - ends[3]) // 2])
    log = read_match(cut)
    assert log.truncated and log.recorded_until == 3.0
    v = verify(cut)
    assert v.identical, v.message
    assert "truncated after 3 s" in v.message and "compared up to 3.000 s" in v.message
    # and a tampered pose inside the span is found in the cut file
    log = read_match(recorded)
    i = body_index(log, "robot", 2)

    def edit(topic, t, payload):
        if topic != S.POSES or t != 64 * STEP_NS:
            return payload
        step, keyframe, recs = decode_poses(payload)
        recs = recs.copy()
        recs["p"][i, 2] += 0.5
        return S.encode_poses(step, keyframe, recs)

    bad = rewrite(recorded, tmp_path / "bad.mcap", edit)
    cut.write_bytes(bad.read_bytes()[: chunk_ends(bad)[3] + 10])
    v = verify(cut)
    assert not v.identical and v.first_second == 1
    assert v.differences[0].startswith("1.000 s: robot 2 first differs at step 64")
    assert v.differences[0].endswith(": heading 28.6 deg apart")  # 0.5 rad, in the same place


def test_aborted_recording(tmp_path):
    programs = {"driver.py": DRIVER, "moves.py": MOVES, "printer.py": PRINTER,
                "crasher.py": "import time, robot\nR = robot.Robot()\ntime.sleep(1.3)\nsum(range(30_000_000))\n"}
    match = load_match(make_team(tmp_path / "team", programs))
    outcome = run_match(match, tmp_path / "abort.mcap", wall_limit=0.15)
    assert outcome.result.status == "aborted" and outcome.result.abort.zone == 2
    # the long call starts at 1.3 s, in the turn of step 84 (1.3125 s), which never completed
    assert outcome.result.recorded_until == 84 / 64
    v = verify(outcome.path, wall_limit=0.15)
    assert v.identical, v.message
    assert "aborted at 1.312 s: robot 2's turn ran" in v.message and "compared up to 1.297 s" in v.message


def _record_script(match_path, out, duration=None):
    return textwrap.dedent(f"""
        from robocon.engine.config import load_match, with_overrides
        from robocon.engine.match import run_match
        match = with_overrides(load_match({str(match_path)!r}), duration={duration!r})
        run_match(match, {str(out)!r})
    """)


SLOW = """\
import time
import robot
R = robot.Robot()
R.motors[1] = 20
while True:
    sum(range(200_000))   # real time, no simulated time: the recording runs slowly
    time.sleep(0.05)
    print(R.motors[1])
"""


def test_killed_recording(tmp_path):
    """A recording killed with SIGKILL leaves NAME.partial; it verifies up to its last second."""
    match_path = make_team(tmp_path / "team", {"slow.py": SLOW},
                           match='duration = 100\n[[robots]]\nprogram = "../programs/slow.py"\n')
    out = tmp_path / "killed.mcap"
    partial = tmp_path / "killed.mcap.partial"
    env = dict(os.environ, PYTHONHASHSEED="0")
    child = subprocess.Popen([sys.executable, "-c", _record_script(match_path, out)], env=env)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            time.sleep(0.05)
            try:
                if len(read_match_bytes(partial.read_bytes()).hashes) >= 3:
                    break
            except (OSError, MatchFileError):
                pass
        assert child.poll() is None, "the recording ended before it could be killed"
        child.send_signal(signal.SIGKILL)
    finally:
        child.kill()
        child.wait()
    assert not out.exists()
    log = read_match(partial)
    seconds = int(log.recorded_until)
    assert log.truncated and seconds >= 3 and log.result is None
    v = verify(partial)
    assert v.identical, v.message
    assert f"truncated after {seconds} s" in v.message
    repair = pytest.importorskip("robocon.formats.repair")
    # what the supervisor makes of such a file: finished, marked aborted at its last whole second
    finished = repair.finish_partial(partial, out, "aborted", Abort(None, None, None, "killed"))
    v = verify(finished.path)
    assert v.identical, v.message
    assert f"aborted at {seconds}.000 s: killed" in v.message


# -- hash order ------------------------------------------------------------------------------------


HASHY = """\
import robot
R = robot.Robot()
names = {"alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa", "lambda", "mu"}
print(sorted(names) == list(names), list(names))
"""


def _verify_in_child(path, hash_seed):
    script = ("import json, sys\nfrom robocon.verify import verify\nv = verify(sys.argv[1])\n"
              "print(json.dumps({'identical': v.identical, 'message': v.message, 'differences': v.differences}))\n")
    env = dict(os.environ, PYTHONHASHSEED=hash_seed)
    done = subprocess.run([sys.executable, "-c", script, str(path)], env=env, capture_output=True, text=True,
                          check=True, timeout=120)
    return json.loads(done.stdout)


def test_hash_order_dependent_program(tmp_path):
    match_path = make_team(tmp_path / "team", {"hashy.py": HASHY},
                           match='duration = 1\n[[robots]]\nprogram = "../programs/hashy.py"\n')
    out = tmp_path / "hashy.mcap"
    env = dict(os.environ, PYTHONHASHSEED="0")
    subprocess.run([sys.executable, "-c", _record_script(match_path, out)], env=env, check=True, timeout=120)
    # The re-simulation runs in the supervised simulation process, under the fixed hash seed of
    # `robocon record`, whatever the seed of the process that asks for it.
    assert verify_ok(_verify_in_child(out, "0"))
    assert verify_ok(_verify_in_child(out, "1"))
    # A file recorded (in process) under another hash seed prints the set in another order.
    other_seed = tmp_path / "hashy-seed1.mcap"
    subprocess.run([sys.executable, "-c", _record_script(match_path, other_seed)],
                   env=dict(os.environ, PYTHONHASHSEED="1"), check=True, timeout=120)
    other = _verify_in_child(other_seed, "0")
    assert not other["identical"]
    assert other["differences"][0].startswith("0.000 s: robot 0's output differs at line 1")


def verify_ok(result):
    return result["identical"] and result["differences"] == []


# -- bad files -------------------------------------------------------------------------------------


def test_bad_files(recorded, tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(os.urandom(3000))
    with pytest.raises(MatchFileError):
        verify(junk)
    with pytest.raises(MatchFileError, match="cannot read"):
        verify(tmp_path / "missing.mcap")
    cases = {
        "absolute": (S.SOURCE, lambda o: o.update(path="/tmp/evil.py"), "is an absolute path"),
        "climbing": (S.SOURCE, lambda o: o.update(path="../" * 40 + "evil.py"), "climbs more than 32"),
        "program": (S.INPUTS, lambda o: o["config"]["robots"][0].update(program="/etc/passwd"),
                    "is an absolute path"),
        "config": (S.INPUTS, lambda o: o["config"]["robots"][1]["config"]["body"].update(mass=-1),
                   "embedded match config is invalid"),
    }
    for name, (topic, change, problem) in cases.items():
        path = rewrite(recorded, tmp_path / f"{name}.mcap", edit_json(topic, lambda t, o: True, change))
        with pytest.raises(MatchFileError, match=problem) as info:
            verify(path)
        assert "\n" not in str(info.value) and str(info.value).startswith(str(path))
    assert not Path("/tmp/evil.py").exists()


# -- hostile inputs --------------------------------------------------------------------------------

_tricky = st.sampled_from([None, True, 0, -1, 2**70, 1.5, float("inf"), float("nan"), "", "x", "../x.py",
                           "/abs.py", [], {}, [None], {"": None}])


def _mutate(draw, value):
    return mutate(draw, value, _tricky, depth=4)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_hostile_inputs_never_crash_verify(recorded, tmp_path, data):
    """Whatever the embedded inputs or sources say, verify gives a verdict or one MatchFileError
    line, and writes nothing outside its temporary folder."""
    topic = data.draw(st.sampled_from([S.INPUTS, S.SOURCE]), label="topic")
    picked = {}

    def edit(t_topic, t, payload):
        if t_topic != topic or picked:
            return payload
        obj = _mutate(data.draw, json.loads(payload))
        picked["obj"] = obj
        return S.dumps(obj)

    path = rewrite(recorded, tmp_path / "hostile.mcap", edit)
    cfg = picked["obj"].get("config") if isinstance(picked["obj"], dict) else None
    # a longer match would only make the example slow
    assume(not isinstance(cfg, dict) or cfg.get("duration") in (5, 5.0, None, "x", True, -1, float("nan")))
    before = sorted(p.name for p in tmp_path.iterdir())
    try:
        v = verify(path)
    except MatchFileError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(str(path))
    else:
        assert isinstance(v.identical, bool) and isinstance(v.message, str)
        assert all(isinstance(d, str) for d in v.differences)
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert not Path("/abs.py").exists()


# It lets go of its hoard as it crashes: a crashed program's globals stay alive, and memory it
# keeps can starve the recorder itself (a separate problem, reported to the lead).
HUNGRY = """\
import robot
R = robot.Robot()
R.motors[1] = R.motors[2] = 20
hoard = []
try:
    while True:
        hoard.append(bytearray(1 << 20))
except MemoryError:
    hoard.clear()
    raise
"""


def test_memory_limit_contains_the_re_simulation(tmp_path):
    """A program that allocates without end is stopped by the memory limit when recorded and when
    re-simulated; verify gives a verdict and leaves the process's limit as it was."""
    match_path = make_team(tmp_path / "team", {"hungry.py": HUNGRY},
                           match='duration = 2\n[[robots]]\nprogram = "../programs/hungry.py"\n')
    out = tmp_path / "hungry.mcap"
    recording = subprocess.run([sys.executable, "-m", "robocon", "record", "--match", str(match_path), "-o",
                                str(out), "-q", "--memory-limit", "64"], timeout=120, capture_output=True, text=True, cwd=tmp_path)
    assert recording.returncode == 0, recording.stderr
    [robot] = read_match(out).result.to_json()["robots"]
    assert robot["status"] == "crashed" and robot["error"]["type"] == "MemoryError" and robot["error"]["line"] == 7
    script = textwrap.dedent("""
        import json, resource, sys
        from robocon.verify import verify
        before = resource.getrlimit(resource.RLIMIT_AS)
        v = verify(sys.argv[1], memory_limit=64 << 20)
        assert resource.getrlimit(resource.RLIMIT_AS) == before
        print(json.dumps({"identical": v.identical, "text": v.message + "\\n".join(v.differences)}))
    """)
    env = dict(os.environ, PYTHONHASHSEED="0")
    done = subprocess.run([sys.executable, "-c", script, str(out)], env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    # where exactly the allocation fails depends on the process's own size, so the crash may come
    # a little earlier or later than recorded; if it differs, that is what the verdict says
    assert result["identical"] or "robot 0" in result["text"]
