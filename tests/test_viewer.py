"""The viewer: timeline/data model, scene geometry, the app on a viser server, serve() and live mode.

Expectations are worked out by hand from small hand-made matches. Match files are written with
robocon.formats' MatchWriter (never with the engine), so these tests need no simulation.
"""

from __future__ import annotations

import contextlib
import io
import math
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from robocon.formats.reader import MatchLog, read_match
from robocon.formats.records import (Arena, BreakdownItem, Event, LogLine, Result, Scene, ScoreChange, SeeCamera,
                                     SeeRecord)
from robocon.formats.writer import MatchWriter
from robocon.viewer import geometry as G

STEP = 15_625_000
SEC = 1_000_000_000


# -- hand-made matches ---------------------------------------------------------------------------

def arena(markers=((0, (-3.0, -2.5, 0.175), (1.0, 0.0)), (3, (-3.0, 0.5, 0.175), (1.0, 0.0)))) -> dict:
    return {
        "size": 6.0, "token_marker": 0.1,
        "zones": [{"zone": 0, "rect": [-3.0, -1.0, -2.5, 1.0], "colour": "yellow"},
                  {"zone": 1, "rect": [-1.0, 2.5, 1.0, 3.0], "colour": "green"}],
        "wall_markers": [{"code": c, "centre": list(p), "normal": list(n), "size": 0.25} for c, p, n in markers],
    }


def scene(robots=(0, 1), tokens=(32, 45), camera=None):
    camera = camera or {"height": 0.2, "forward": 0.2, "pitch": 0.0}
    bodies = [{"kind": "robot", "ident": z, "length": 0.4, "width": 0.3, "height": 0.3} for z in robots]
    bodies += [{"kind": "token", "ident": c, "length": 0.11, "width": 0.11, "height": 0.11} for c in tokens]
    return Scene.from_json({"arena": arena(), "bodies": bodies,
                            "robots": [{"zone": z, "program": f"bot{z}.py", "camera": dict(camera)} for z in robots]})


def robot_poses(t_ns: int) -> np.ndarray:
    """Robot 0 drives east from (-2, 0) at 0.4 m/s; robot 1 drives south from (0, 2) at 0.2 m/s;
    token 32 rests at (0, 0), token 45 at (1, -1)."""
    s = t_ns / 1e9
    return np.array([[-2 + 0.4 * s, 0.0, 0.0], [0.0, 2 - 0.2 * s, -math.pi / 2],
                     [0.0, 0.0, 0.0], [1.0, -1.0, 0.0]], np.float32)


LOGS = [  # (t_ns, zone, stream, text, file, line)
    (20_000, 0, "stdout", "hello", "bot0.py", 3),
    (1 * SEC, 0, "stdout", "tick 0", "bot0.py", 7),
    (2 * SEC, 1, "stdout", "robot one here", "bot1.py", 4),
    (3 * SEC, 0, "traceback", "Traceback (most recent call last):", "bot0.py", 9),
    (3 * SEC, 0, "traceback", "ZeroDivisionError: division by zero", "bot0.py", 9),
]
CRASH = {"type": "ZeroDivisionError", "message": "division by zero", "file": "bot0.py", "line": 9,
         "traceback": "Traceback (most recent call last):\n  File \"bot0.py\", line 9\nZeroDivisionError: division by zero\n"}
SCORES = {0.25: {0: 0, 1: 0}, 0.5: {0: 0, 1: 0, 2: 1}, 0.75: {2: 1}, 1.0: {0: 5, 2: 1}}


# Why: team 2's left-zone point at 0.5 s; ore 32 pushed into zone 0 by robot 0 at 1 s.
CHANGES = [
    ScoreChange(SEC // 2, None, None, BreakdownItem(None, 2, 1, "left zone"), ("left-zone point",)),
    ScoreChange(SEC, 32, None, BreakdownItem(32, 0, 5, "zone"), ("entered zone", "control gained"), zone=0, by=(0,)),
]


def score_at(seconds: float) -> dict:
    """The score samples of the hand-made match: team 2 gets 1 at 0.5 s, team 0 gets 5 at 1 s."""
    if seconds >= 1.0:
        return {0: 5, 1: 0, 2: 1, 3: 0}
    if seconds >= 0.5:
        return {0: 0, 1: 0, 2: 1, 3: 0}
    return {0: 0, 1: 0, 2: 0, 3: 0}


def see_record(zone, t_capture, seen=(), rejected=()):
    return SeeRecord.from_json({
        "zone": zone, "t_capture": t_capture, "t_return": t_capture + 640_000_000, "res": [640, 480],
        "camera": {"position": [0.0, 1.8, 0.2], "heading": -math.pi / 2, "pitch": 0.0, "fx": 463.0,
                   "fy": 463.0, "width": 640, "height": 480},
        "seen": list(seen), "rejected": list(rejected)})


SEEN_WALL = {"code": 3, "body": None, "face": "wall", "dist": 3.0, "rot_y": 0.0, "world": [-3.0, 0.5, 0.175],
             "corners_px": [[100.0, 200.0], [140.0, 200.0], [140.0, 240.0], [100.0, 240.0]]}
SEEN_TOKEN = {"code": 32, "body": 2, "face": "+y", "dist": 1.8, "rot_y": 0.0, "world": [0.0, 0.055, 0.055]}
REJECTED = {"code": 45, "body": 3, "face": "+y", "dist": 3.0, "rot_y": 10.0, "world": [1.0, -0.945, 0.055],
            "reason": "occluded", "by": 2}


def make_log(seconds=5, sees=(), truncated=False, result=True, events=(), changes=True) -> MatchLog:
    """A MatchLog of the hand-made match, built directly (as read_match would return it)."""
    n = seconds * 64 + 1
    times = np.arange(n, dtype=np.int64) * STEP
    poses = np.stack([robot_poses(int(t)) for t in times])
    logs = [LogLine(*row) for row in LOGS if row[0] <= times[-1]]
    evs = [Event(0, 0, "started", {"program": "bot0.py"}), Event(0, 1, "started", {"program": "bot1.py"})]
    if 3 * SEC <= times[-1]:
        evs.append(Event(3 * SEC, 0, "crashed", {"error": CRASH}))
    evs += list(events)
    scores = [(round(s * SEC), {**{k: 0 for k in range(4)}, **v}) for s, v in sorted(SCORES.items())]
    final = Result.from_json({"status": "complete", "recorded_until": float(seconds),
                              "scores": {"0": 5, "1": 0, "2": 1, "3": 0},
                              "breakdown": [{"code": 32, "team": 0, "points": 5, "for": "zone"}], "robots": []})
    return MatchLog(path="m.mcap", inputs={"config": {"duration": 180.0}}, sources={}, scene=scene(),
                    pose_times=times, poses=poses, logs=logs, events=evs, scores=scores, hashes=[],
                    result=final if result else None, complete=not truncated, truncated=truncated,
                    recorded_until=float(seconds), notes=[], sees=list(sees),
                    score_changes=[c for c in CHANGES if changes and c.t_ns <= times[-1]])


def robot_poses_b(t_ns: int) -> np.ndarray:
    """Match b, "another version of the program": robot 0 drives at 0.5 m/s instead of 0.4 after
    1.5 s, so from step 97 (1.515625 s) on it is 0.1 m further east per second."""
    poses = robot_poses(t_ns)
    s = t_ns / 1e9
    if s > 1.5:
        poses[0, 0] = -2 + 0.4 * 1.5 + 0.5 * (s - 1.5)
    return poses


LOGS_B = [row if row[3] != "robot one here" else (*row[:3], "robot one there", *row[4:]) for row in LOGS]


def write_match(path: Path, seconds=10, finish=True, until=None, variant=False) -> Path:
    """Write the hand-made match as a real match file with MatchWriter (flushed every second);
    with finish=False it stays NAME.partial, cut after second `until` (default: all). variant=True
    writes match b: robot 0 faster after 1.5 s (robot_poses_b), robot 1 printing "robot one
    there" at 2 s, and the state hashes differing from second 2 on."""
    w = MatchWriter(path)
    w.inputs({"version": "test", "seed": 0, "config": {"duration": float(seconds)}, "files": {}})
    w.scene(scene())
    logs = sorted(LOGS_B if variant else LOGS)
    poses_at = robot_poses_b if variant else robot_poses
    last = seconds * 64 if until is None else until * 64
    for step in range(last + 1):
        t = step * STEP
        while logs and logs[0][0] <= t:
            row = logs.pop(0)
            w.log(*row)
            if row[2] == "traceback" and row[4:] == ("bot0.py", 9) and "Zero" in row[3]:
                w.event(row[0], 0, "crashed", error=CRASH)
        w.poses(t, step, poses_at(t))
        if step and step % 16 == 0:
            w.score(t, score_at(t / 1e9))
            for change in CHANGES:
                if change.t_ns == t:
                    w.score_change(change)
        if step and step % 64 == 0:
            w.state_hash(t, step // 64, ("1" if variant and step >= 128 else "0") * 64)
            w.flush()
    if finish:
        w.result(last * STEP, Result.from_json({"status": "complete", "recorded_until": float(seconds),
                                                "scores": {"0": 5, "1": 0, "2": 1, "3": 0},
                                                "breakdown": [{"code": 32, "team": 0, "points": 5, "for": "zone"},
                                                              {"code": None, "team": 2, "points": 1,
                                                               "for": "left zone"}],
                                                "robots": []}))
        w.finish()
        return path
    w.close_partial()
    return w.partial_path


# -- the data model ------------------------------------------------------------------------------

def test_frame_index_for_a_time():
    from robocon.viewer.model import MatchView

    v = MatchView(make_log(seconds=2))
    assert v.n_frames == 129 and v.start_ns == 0 and v.end_ns == 2 * SEC
    assert v.frame_at(0) == 0
    assert v.frame_at(STEP - 1) == 0
    assert v.frame_at(STEP) == 1
    assert v.frame_at(1 * SEC) == 64
    assert v.frame_at(1 * SEC + STEP // 2) == 64
    assert v.frame_at(-5) == 0
    assert v.frame_at(10 * SEC) == 128


def test_stepping_frames_and_seconds():
    from robocon.viewer.model import MatchView

    v = MatchView(make_log(seconds=2))
    assert v.step_frames(0, 1) == STEP
    assert v.step_frames(20_000_000, 1) == 2 * STEP  # shows frame 1 (15.625 ms): on to frame 2
    assert v.step_frames(20_000_000, -1) == STEP  # back to the frame it shows
    assert v.step_frames(STEP, -1) == 0
    assert v.step_frames(0, -1) == 0
    assert v.step_frames(2 * SEC, 1) == 2 * SEC
    assert v.step_seconds(500_000_000, 1) == 1_500_000_000
    assert v.step_seconds(500_000_000, -1) == 0
    assert v.step_seconds(1_500_000_000, 1) == 2 * SEC


def test_next_and_previous_event_for_all_and_per_robot():
    from robocon.viewer.model import MatchView

    v = MatchView(make_log(seconds=5, sees=[see_record(1, 2_500_000_000, [SEEN_WALL])]))
    # All robots: hello at 20 us, team 2's score at 0.5 s (the 0.25 s sample changes nothing),
    # tick + team 0's score at 1 s, robot 1's print at 2 s, its see() at 2.5 s, the crash at 3 s.
    seq, t = [], -1
    while (t := v.next_mark(t)) is not None:
        seq.append(t)
    assert seq == [20_000, SEC // 2, SEC, 2 * SEC, 2_500_000_000, 3 * SEC]
    assert v.next_mark(0, zone=0) == 20_000
    assert v.next_mark(20_000, zone=0) == SEC  # team 2's score is not robot 0's
    assert v.next_mark(SEC, zone=0) == 3 * SEC
    assert v.next_mark(3 * SEC, zone=0) is None
    assert v.next_mark(0, zone=1) == 2 * SEC
    assert v.next_mark(0, zone=2) == SEC // 2  # team 2 has no robot, but its score changed
    assert v.prev_mark(3 * SEC, zone=1) == 2_500_000_000
    assert v.prev_mark(2_500_000_000, zone=1) == 2 * SEC
    assert v.prev_mark(20_000) is None
    assert v.prev_mark(10 * SEC) == 3 * SEC
    # Kinds.
    assert v.next_mark(0, kind="see") == 2_500_000_000
    assert v.next_mark(0, kind="error") == 3 * SEC
    assert v.next_mark(0, kind="score") == SEC // 2
    assert v.next_mark(SEC // 2, kind="score") == SEC
    assert v.next_mark(SEC, kind="score") is None
    assert v.next_mark(0, zone=1, kind="print") == 2 * SEC
    texts = [m.text for m in v.marks_at(SEC)]
    assert "robot 0 printed: tick 0 (bot0.py:7)" in texts
    assert "team 0 yellow +5 (0 \u2192 5): token 32 (ore) now in zone 0, now controlled by robot 0" in texts
    assert [m.text for m in v.marks_at(SEC // 2)] == [
        "team 2 red +1 (0 \u2192 1): robot 2 has been entirely outside its zone (the left-zone point)"]
    # A file written before score changes were recorded: the numbers only.
    old = MatchView(make_log(seconds=5, changes=False))
    assert "team 0 yellow +5 (0 \u2192 5)" in [m.text for m in old.marks_at(SEC)]
    assert [m.kind for m in v.marks_at(3 * SEC, zone=0, kind="error")] == ["error", "error", "error"]
    assert v.marks_at(2_500_000_000)[0].text == "robot 1 see(): 1 marker (3)"


def test_the_event_strip_marks_each_kind_in_its_robots_colour():
    from robocon.viewer import panels as P
    from robocon.viewer.model import MatchView

    v = MatchView(make_log(seconds=5, sees=[see_record(1, 2_500_000_000, [SEEN_WALL])]))
    times, zones, kinds = v.mark_arrays()
    assert times.tolist() == sorted(times.tolist()) and len(times) == 9
    assert v.mark_arrays(zone=1)[0].tolist() == [2 * SEC, 2_500_000_000]
    assert v.mark_arrays(kind="score")[1].tolist() == [2, 0]
    html = P.strip_html(v, 0, 5 * SEC)
    assert "data-lo='0.000000' data-hi='5.000000'" in html
    rects = re.findall(r"<rect x='([\d.]+)' y='([\d.]+)' width='([\d.]+)' height='([\d.]+)' fill='(#\w+)' "
                       r"data-t='([\d.]+)'>", html)
    # 500 bins over 5 s (2 units of the 1000-wide strip per bin): print row 0 (hello at 20 us and
    # tick at 1 s in robot 0's lane, robot 1's line at 2 s in its lane), see() row 1, error row 2
    # (the traceback's two lines and the crash, at 3 s: one bar), score row 3 (team 2, team 0).
    yellow, green, red = (P.css_rgb(G.team_colour(z)) for z in (0, 1, 2))
    assert [(float(x), float(y), colour, float(t)) for x, y, _, _, colour, t in rects] == [
        (0.0, 0.0, yellow, 0.00002), (200.0, 0.0, yellow, 1.0), (400.0, 2.5, green, 2.0),
        (500.0, 14.5, green, 2.5), (600.0, 24.0, yellow, 3.0), (200.0, 36.0, yellow, 1.0), (100.0, 41.0, red, 0.5)]
    assert {(w, h) for _, _, w, h, _, _ in rects} == {("12.0", "2.50")}  # at least 12 units wide; 4 lanes
    assert "<title>0.500 s: team 2 red +1 (0 \u2192 1): robot 2 has been entirely outside its zone" in html
    # One robot: its lane fills each row; another kind chosen: the others are dimmed.
    one = P.strip_html(v, 0, 5 * SEC, zone=1, kind="see")
    assert re.findall(r"height='([\d.]+)' fill='#\w+' data-t='([\d.]+)'", one) == [("10.00", "2.000000"),
                                                                                  ("10.00", "2.500000")]
    assert re.findall(r"<g opacity='([\d.]+)'>", one) == ["0.25", "1", "0.25", "0.25"]
    # Where two matches part: a red bar across every row.
    assert "class='divergence' x='397.0' y='0' width='6' height='46'" in P.strip_html(v, 0, 5 * SEC,
                                                                                       divergence_ns=2 * SEC)


def test_the_score_plot_arrays_and_its_cursor():
    from robocon.viewer import panels as P
    from robocon.viewer.model import MatchView

    v = MatchView(make_log(seconds=2))
    plot = P.ScorePlot([v])
    assert plot.x_range == (0.0, 2.0) and plot.y_range == (-1.0, 6.0)
    x, *teams, cursor = plot.data(600_000_000)
    # 0 s (all 0), the samples at 0.25 and 0.5 s, the cursor (three points at 0.6 s), 0.75 and 1 s.
    assert x.tolist() == [0.0, 0.25, 0.5, 0.6, 0.6, 0.6, 0.75, 1.0]
    assert teams[2].tolist() == [0, 0, 1, 1, 1, 1, 1, 1] and teams[0].tolist() == [0] * 7 + [5]
    assert cursor.tolist() == [-1, -1, -1, -1, 6, -1, -1, -1]
    x, *_, cursor = plot.data(0)
    assert x.tolist()[:4] == [0.0, 0.0, 0.0, 0.0] and cursor.tolist()[:4] == [-1, -1, 6, -1]
    # Samples where nothing changes, between others where nothing changes, are left out: the
    # lines drawn through the points kept are the lines through every sample.
    log = make_log(seconds=5)
    log.scores += [(k * SEC // 4, {0: 5, 1: 0, 2: 1, 3: 0}) for k in range(5, 21)]  # 1.25 s to 5 s, as at 1 s
    v = MatchView(log)
    plot = P.ScorePlot([v])
    assert (plot.times / SEC).tolist() == [0.0, 0.25, 0.5, 0.75, 1.0, 5.0]
    every, values = v.score_series()
    for team in range(4):
        np.testing.assert_array_equal(np.interp(every, plot.times, plot.columns[team]), values[:, team])


def test_console_lines_up_to_a_time_with_file_and_line():
    from robocon.viewer.model import MatchView

    v = MatchView(make_log(seconds=5))
    lines, n = v.console(0, 0)
    assert n == 1 and lines[0].stream == "status" and lines[0].text == "program started: bot0.py"
    lines, n = v.console(0, 1 * SEC - 1)
    assert n == 2 and (lines[1].text, lines[1].where, lines[1].t_ns) == ("hello", "bot0.py:3", 20_000)
    lines, n = v.console(0, 3 * SEC - 1)
    assert n == 3 and lines[-1].text == "tick 0"
    lines, n = v.console(0, 3 * SEC)
    # The traceback lines, then the crash note after them (same time).
    assert n == 6
    assert [c.stream for c in lines[3:]] == ["traceback", "traceback", "error"]
    assert lines[-1].text == "program crashed: ZeroDivisionError at bot0.py:9: division by zero"
    lines, n = v.console(0, 3 * SEC, limit=2)
    assert n == 6 and len(lines) == 2 and lines[-1].stream == "error"
    assert v.console_count(1, 2 * SEC) == 2 and v.console(1, 2 * SEC)[0][-1].where == "bot1.py:4"
    assert v.console(3, 5 * SEC) == ([], 0)  # no such robot


def test_a_console_window_is_the_tail_of_the_whole_console_at_every_time_and_limit():
    # The window merges only the tails of a robot's lines and notes; it must be exactly the last
    # `limit` of the whole console up to t, notes after lines at the same time (the crash at 3 s).
    import dataclasses

    from robocon.viewer.model import MatchView

    log = make_log(seconds=5)
    shuffled = dataclasses.replace(log, logs=list(log.logs)[::-1])  # lines made by hand, out of order
    for v in (MatchView(log), MatchView(shuffled)):
        for zone in (0, 1):
            whole = v.console_lines(zone)
            for t in sorted({c.t_ns for c in whole} | {0, 2 * SEC + 1, 10 * SEC}):
                upto = [c for c in whole if c.t_ns <= t]
                for limit in (0, 1, 2, 3, 200):
                    keys, n = v.console_window(zone, t, limit)
                    assert n == len(upto) == v.console_count(zone, t)
                    assert [v.console_entry(k) for k in keys] == (upto[max(0, len(upto) - limit):] if limit else [])
    assert [c.stream for c in MatchView(log).console_lines(0)][-3:] == ["traceback", "traceback", "error"]


def test_robot_state_and_crashes():
    from robocon.viewer.model import MatchView

    v = MatchView(make_log(seconds=5, events=[Event(4 * SEC, 1, "finished", {"exit_code": 0})]))
    assert v.robot_state(0, 3 * SEC - 1).status == "running"
    state = v.robot_state(0, 3 * SEC)
    assert state.status == "crashed" and state.error_t_ns == 3 * SEC
    assert state.detail == "ZeroDivisionError at bot0.py:9: division by zero"
    assert state.error.traceback.startswith("Traceback")
    assert v.robot_state(1, 4 * SEC - 1).status == "running"
    assert (v.robot_state(1, 4 * SEC).status, v.robot_state(1, 4 * SEC).detail) == ("finished", "exit code 0")
    assert v.crashes_upto(3 * SEC - 1) == [] and [e.zone for e in v.crashes_upto(3 * SEC)] == [0]


def test_score_at_a_time_and_final():
    from robocon.viewer.model import MatchView

    v = MatchView(make_log(seconds=2))
    assert v.score_at(0) == {0: 0, 1: 0, 2: 0, 3: 0}
    assert v.score_at(SEC // 2 - 1) == {0: 0, 1: 0, 2: 0, 3: 0}
    assert v.score_at(SEC // 2) == {0: 0, 1: 0, 2: 1, 3: 0}
    assert v.score_at(SEC - 1) == {0: 0, 1: 0, 2: 1, 3: 0}
    assert v.score_at(SEC) == {0: 5, 1: 0, 2: 1, 3: 0}
    assert v.final.to_json()["scores"] == {"0": 5, "1": 0, "2": 1, "3": 0}
    assert MatchView(make_log(seconds=2, result=False)).final is None


def test_score_events_and_the_final_breakdown_with_when_each_line_was_earned():
    from robocon.viewer.model import MatchView, change_text

    v = MatchView(make_log(seconds=5))
    assert [(e.t_ns, e.team, e.before, e.after) for e in v.score_events] == [(SEC // 2, 2, 0, 1), (SEC, 0, 0, 5)]
    assert v.score_events_upto(SEC - 1) == v.score_events[:1]
    assert v.score_events_upto(5 * SEC) == v.score_events[::-1]  # the newest first
    assert v.score_events_upto(5 * SEC, limit=1) == v.score_events[1:]
    [line] = v.final_lines()
    assert (line.earned_ns, line.text) == (SEC, "token 32 (ore) in zone 0: +5 to team 0 yellow")
    # Without the file's score changes the moment is not known.
    assert [x.earned_ns for x in MatchView(make_log(seconds=5, changes=False)).final_lines()] == [None]
    # A token taken back out after it scored: its final line is not linked to an older moment.
    back = ScoreChange(2 * SEC, 32, BreakdownItem(32, 0, 5, "zone"), None, ("left zone",), was_zone=0)
    log = make_log(seconds=5)
    log.score_changes.append(back)
    assert [x.earned_ns for x in MatchView(log).final_lines()] == [None]


@pytest.mark.parametrize("change, text", [
    (ScoreChange(0, 45, None, BreakdownItem(45, 1, 7, "zone"), ("entered zone",), zone=1),
     "token 45 (gold of team 1) now in zone 1"),
    (ScoreChange(0, 48, BreakdownItem(48, 0, -2, "zone"), BreakdownItem(48, 2, 3, "control"),
                 ("left zone", "control gained"), was_zone=0, by=(2,)),
     "token 48 (gold of team 2) out of zone 0, now controlled by robot 2"),
    (ScoreChange(0, 36, BreakdownItem(36, 1, 1, "control"), BreakdownItem(36, None, 0, "void"),
                 ("control gained", "voided"), by=(1, 3), was_by=(1,)),
     "token 36 (ore) controlled by robots 1 and 3: it scores nothing"),
    (ScoreChange(0, 36, BreakdownItem(36, None, 0, "void"), BreakdownItem(36, 3, 1, "control"), ("control lost",),
                 by=(3,), was_by=(1, 3)),
     "token 36 (ore) no longer controlled by robot 1"),
    (ScoreChange(0, 40, BreakdownItem(40, 2, 1, "control"), None, ("control lost",), was_by=(2,)),
     "token 40 (ore) no longer controlled by robot 2"),
    (ScoreChange(0, None, None, BreakdownItem(None, 3, 1, "left zone"), ("left-zone point",)),
     "robot 3 has been entirely outside its zone (the left-zone point)"),
])
def test_what_a_score_change_says(change, text):
    from robocon.viewer.model import change_text

    assert change_text(change) == text


def test_vision_records_by_time():
    from robocon.viewer.model import MatchView

    a = see_record(1, 2_500_000_000, [SEEN_WALL, SEEN_TOKEN], [REJECTED])
    b = see_record(1, 4_000_000_000, [])
    v = MatchView(make_log(seconds=5, sees=[b, a]))  # out of order on purpose
    assert v.latest_see(1, 2_499_999_999) is None
    assert v.latest_see(1, 2_500_000_000) is a
    assert v.latest_see(1, 3_499_999_999) is a
    assert v.latest_see(1, 3_500_000_000) is None  # a full second after the capture
    assert v.latest_see(1, 4_000_000_000) is b
    assert v.latest_see(0, 4_000_000_000) is None
    assert v.seen_recently(3_000_000_000) == (frozenset({3}), frozenset({2}))
    assert v.seen_recently(3_500_000_000) == (frozenset(), frozenset())
    # No channel at all (a file from before vision): nothing, and no failure.
    empty = MatchView(make_log(seconds=5))
    assert empty.latest_see(1, 3 * SEC) is None and empty.seen_recently(3 * SEC) == (frozenset(), frozenset())
    assert empty.next_mark(0, kind="see") is None


def test_truncated_notice():
    from robocon.viewer.model import MatchView

    v = MatchView(make_log(seconds=3, truncated=True, result=False))
    assert v.notices() == ["This match file is cut off: it shows the match up to 3 s (of 180 s), "
                           "its last complete second."]
    assert v.notices(cut_off=False) == []
    assert MatchView(make_log(seconds=3)).notices() == []
    # A warning several robots got at the same line is said once, naming them; others on their own.
    same = {"message": "see(res=(1920, 1440)) hung", "file": "bot.py", "line": 7}
    events = [Event(0, z, "warning", same) for z in (2, 0, 1, 0)] + [Event(0, None, "warning", {"message": "late"})]
    assert MatchView(make_log(seconds=3, events=events)).notices() == [
        "Warning (robots 0, 1 and 2, bot.py:7): see(res=(1920, 1440)) hung", "Warning: late"]


def _last_chunk_end(data: bytes) -> int:
    """Where the last Chunk record of an MCAP file ends (its message indexes follow it)."""
    from mcap_doctor import CHUNK, whole_records

    return max(offset + len(raw) for offset, opcode, raw in whole_records(data) if opcode == CHUNK)


def test_truncated_real_file_opens_to_its_last_whole_second(tmp_path):
    from robocon.viewer.model import MatchView

    partial = write_match(tmp_path / "cut.mcap", seconds=10, finish=False, until=4)
    data = partial.read_bytes()
    cut = tmp_path / "cut2.mcap"
    cut.write_bytes(data[: _last_chunk_end(data) - 200])  # and damage the end of the last second
    for path, whole in ((partial, 4), (cut, 3)):
        v = MatchView(read_match(path))
        assert v.log.truncated and v.end_ns == whole * SEC and v.n_frames == whole * 64 + 1
        assert v.notices()[0].startswith(f"This match file is cut off: it shows the match up to {whole} s")


# -- geometry ------------------------------------------------------------------------------------

def test_yaw_quaternion_and_unit_cube():
    from robocon.viewer import geometry as G

    q = G.yaw_quaternions(np.array([0.0, math.pi / 2, math.pi]))
    np.testing.assert_allclose(q, [[1, 0, 0, 0], [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], [0, 0, 0, 1]], atol=1e-7)
    v, f = G.unit_cube()
    assert v.shape == (8, 3) and f.shape == (12, 3) and np.abs(v).max() == 0.5
    # Every face's normal (right-hand winding) points away from the centre.
    for a, b, c in f:
        n = np.cross(v[b] - v[a], v[c] - v[a])
        assert float(n @ (v[a] + v[b] + v[c])) > 0


def test_instances_follow_the_body_pose():
    from robocon.viewer import geometry as G

    inst = G.build_instances(scene())
    # Robot: body, arrow shaft, arrow head, camera, lens; token: body, plate, halo.
    assert inst.body.tolist() == [0] * 5 + [1] * 5 + [2] * 3 + [3] * 3
    pos = np.zeros((len(inst), 3), np.float32)
    wxyz = np.zeros((len(inst), 4), np.float32)
    poses = np.array([[1.0, 2.0, math.pi / 2], [0, 0, 0], [0.5, 0.5, 0], [np.nan, np.nan, np.nan]], np.float32)
    inst.place(poses, pos, wxyz)
    np.testing.assert_allclose(pos[0], [1.0, 2.0, 0.15], atol=1e-6)  # robot body centre
    # Camera box: 0.2 - 0.015 ahead of the centre, which faces +y, at the camera height 0.2.
    np.testing.assert_allclose(pos[3], [1.0, 2.185, 0.2], atol=1e-6)
    np.testing.assert_allclose(wxyz[0], [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], atol=1e-6)
    np.testing.assert_allclose(pos[10], [0.5, 0.5, 0.055], atol=1e-6)  # token 32's body
    assert pos[13, 2] == G.HIDDEN_Z  # token 45 has no pose yet
    np.testing.assert_allclose(inst.scale[0], [0.4, 0.3, 0.3])
    assert tuple(inst.colour[0]) == (255, 214, 0)  # team 0 yellow
    assert tuple(inst.colour[11]) == (247, 247, 247)  # ore: a white top plate (0.97)
    assert tuple(inst.colour[14]) == (26, 166, 51)  # gold 45 is team 1's: green plate
    # Halos are hidden until shown.
    assert inst.scale[12].tolist() == [0, 0, 0]
    shown = inst.scales_with_halos({2})
    np.testing.assert_allclose(shown[12], [0.209, 0.209, 0.003], atol=1e-6)
    assert shown[15].tolist() == [0, 0, 0]


def test_token_kinds_and_teams():
    from robocon.viewer import geometry as G

    assert [G.token_team(c) for c in (32, 41, 42, 44, 45, 50, 53)] == [None, None, 0, 0, 1, 2, 3]


def test_frustum_corners_by_hand():
    from robocon.viewer import geometry as G

    cam = {"position": [0.0, 0.0, 0.2], "heading": 0.0, "pitch": 0.0, "fx": 463.0, "fy": 463.0,
           "width": 640, "height": 480}
    segs = G.frustum_segments(SeeCamera.from_json(cam), depth=1.5)
    assert segs.shape == (8, 2, 3)
    # Image top-left is up and to the left (+y for a camera facing +x): 1.5 * 320/463, 1.5 * 240/463.
    np.testing.assert_allclose(segs[0, 1], [1.5, 1.5 * 320 / 463, 0.2 + 1.5 * 240 / 463], atol=1e-5)
    np.testing.assert_allclose(segs[2, 1], [1.5, -1.5 * 320 / 463, 0.2 - 1.5 * 240 / 463], atol=1e-5)
    assert np.allclose(segs[:4, 0], [0, 0, 0.2])
    f, r, u = G.camera_axes(math.pi / 2, 30.0)
    np.testing.assert_allclose(f, [0, math.cos(math.pi / 6), 0.5], atol=1e-12)
    np.testing.assert_allclose(r, [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(u, [0, -0.5, math.cos(math.pi / 6)], atol=1e-12)
    assert math.isclose(G.vertical_fov(G.Intrinsics(640, 480, 463, 463)), 2 * math.atan(240 / 463))


def test_beams_for_seen_and_rejected_markers():
    from robocon.viewer import geometry as G

    rec = see_record(1, SEC, [SEEN_WALL, SEEN_TOKEN], [REJECTED])
    segs, cols = G.beam_segments([rec])
    assert segs.shape == (8 + 2 + 2, 2, 3) and cols.shape == (12, 2, 3)
    assert tuple(cols[0, 0]) == (26, 166, 51)  # robot 1's frustum in green
    np.testing.assert_allclose(segs[8], [[0, 1.8, 0.2], [-3.0, 0.5, 0.175]], atol=1e-6)  # to marker 3
    assert tuple(cols[8, 0]) == (51, 255, 89)
    assert tuple(cols[10, 0]) == (255, 64, 51)  # the rejected marker's X
    np.testing.assert_allclose(segs[10:].reshape(-1, 3).mean(axis=0), [1.0, -0.945, 0.055], atol=1e-6)
    [(text, at)] = G.rejected_labels([rec], scene().bodies)
    assert text == "45 side: occluded by token 32"
    np.testing.assert_allclose(at, (1.0, -0.945, 0.105))
    assert G.rejected_labels([rec])[0][0] == "45 side: occluded by body 2"
    too_small = dict(REJECTED, reason="too small", pixels=12.4, by=None)
    assert G.rejected_labels([see_record(1, 0, [], [too_small])])[0][0] == "45 side: too small (12 px)"
    empty = G.beam_segments([])
    assert empty[0].shape == (0, 2, 3)


def test_one_label_per_token_naming_its_faces_and_neighbours_share_one():
    from robocon.viewer import geometry as G

    # Token 45: its side face blurred (the real reason) and its top too small; token 46 5 cm
    # away, occluded; token 40 far off, partly outside the image; wall marker 3 too small.
    side = dict(REJECTED, reason="blurred", by=None)
    top = dict(REJECTED, face="top", reason="too small", pixels=12.4, by=None, world=[1.0, -1.0, 0.11])
    near = dict(REJECTED, code=46, body=4, face="-x", world=[1.05, -1.0, 0.055])
    # Two of token 47's side faces too small: the larger speaks for both.
    sides = [dict(REJECTED, code=47, body=6, face=f, reason="too small", pixels=px, by=None, world=[0.0, 2.0, 0.055])
             for f, px in (("+x", 29.4), ("-y", 15.0))]
    far = dict(REJECTED, code=40, body=5, face="top", reason="outside image", by=None, world=[-1.0, 1.0, 0.11])
    wall = dict(SEEN_WALL, reason="too small", pixels=33.2)
    labels = G.rejected_labels([see_record(1, 0, [], [side, top, near, far, wall, *sides])], scene().bodies,
                               {1: 40.0})
    assert [text for text, _ in labels] == [
        "3: too small (33 px, needs 40)",
        "40 top: partly outside the image",
        "47 side: too small (29 px, needs 40)",
        "45 side: blurred; top: too small (12 px, needs 40)\n46 side: occluded by token 32",
    ]
    np.testing.assert_allclose([at for _, at in labels], [(-3.0, 0.5, 0.225), (-1.0, 1.0, 0.16), (0.0, 2.0, 0.105),
                                                          (1.0, -0.945, 0.105)])
    # A token one of whose faces was returned gets no label; all robots' labels name the robot.
    seen = dict(SEEN_TOKEN, body=3, code=45)
    assert G.rejected_labels([see_record(1, 0, [seen], [side])]) == []
    both = G.rejected_labels([see_record(1, 0, [], [far]), see_record(0, 0, [], [far])], robot_names=True)
    assert [text for text, _ in both] == ["robot 0: 40 top: partly outside the image\n"
                                          "robot 1: 40 top: partly outside the image"]


def test_robot_camera_view_geometry_by_hand():
    from robocon.viewer import geometry as G

    intr = G.DEFAULT_INTRINSICS  # 640 x 480, f = 463 px
    v43 = 2 * math.atan(240 / 463)
    # A canvas wider than 4:3 fits the image's height; a square one its width.
    assert G.camera_view_fov(intr, 16 / 9) == pytest.approx(v43)
    assert G.camera_view_fov(intr, 4 / 3) == pytest.approx(v43)
    assert G.camera_view_fov(intr, 1.0) == pytest.approx(2 * math.atan(320 / 463))
    # Pixel (0, 0) is up and to the left; the image centre straight ahead.
    assert G.image_point(intr, 0, 0, 1.0) == pytest.approx((1.0, 320 / 463, 240 / 463))
    assert G.image_point(intr, 320, 240, 0.1) == pytest.approx((0.1, 0.0, 0.0))
    segs, verts, faces = G.image_frame(intr, depth=1.0, margin=10)
    assert segs.shape == (4, 2, 3) and verts.shape == (16, 3) and faces.shape == (8, 3)
    np.testing.assert_allclose(segs[0], [[1, 320 / 463, 240 / 463], [1, -320 / 463, 240 / 463]], rtol=1e-6)
    # The shade covers the 10x margin around the frame but not the image itself.
    tri = verts[faces]
    inside = [(abs(t[:, 1]).max() <= 320 / 463 + 1e-6 and abs(t[:, 2]).max() <= 240 / 463 + 1e-6) for t in tri]
    assert not any(inside) and np.abs(verts[:, 1]).max() == pytest.approx(3200 / 463, rel=1e-6)
    # Camera orientations: facing +y (heading 90 deg) turns x into y; pitch up tilts x up.
    w, x, y, z = G.camera_wxyz(math.pi / 2, 0.0)
    assert (w, x, y, z) == pytest.approx((math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)))
    w, x, y, z = G.camera_wxyz(0.0, 90.0)  # looking straight up: x -> z
    rot_x = (1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y))
    assert rot_x == pytest.approx((0.0, 0.0, 1.0), abs=1e-9)
    # The outline of a returned marker, from its corners in pixels.
    outline = G.image_outlines(see_record(1, 0, [SEEN_WALL, SEEN_TOKEN]))
    assert outline.shape == (4, 2, 3)  # the token has no corners in this record
    np.testing.assert_allclose(outline[0, 0], np.array(G.image_point(intr, 100, 200, G.IMAGE_DEPTH * 0.999)),
                               rtol=1e-6)


def test_wall_markers_face_into_the_arena_and_light_up():
    from robocon.viewer import geometry as G

    codes, pos, wxyz, scale = G.wall_marker_instances(Arena.from_json(arena()))
    assert codes.tolist() == [0, 3]
    np.testing.assert_allclose(pos[0], [-2.997, -2.5, 0.175], atol=1e-6)  # just off the west wall
    np.testing.assert_allclose(pos[2], [-2.994, -2.5, 0.175], atol=1e-6)  # its black body in front
    np.testing.assert_allclose(scale[2], [0.004, 0.25 * 10 / 12, 0.25 * 10 / 12], atol=1e-7)
    colours = G.wall_marker_colours(codes, {3})
    assert colours[:2].tolist() == [[247, 247, 247], [51, 255, 89]] and colours[2:].tolist() == [[13, 13, 13]] * 2


def test_overview_camera_frames_the_whole_arena_tightly():
    from robocon.viewer import geometry as G

    for aspect in (0.6, 1.0, 1.8):
        position, look_at = G.overview_camera(6.0, aspect, math.radians(75.0), margin=1.0)
        pos, target = np.array(position), np.array(look_at)
        forward = (target - pos) / np.linalg.norm(target - pos)
        right = np.cross(forward, [0, 0, 1])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        corners = np.array([(x, y, z) for x in (-3.05, 3.05) for y in (-3.05, 3.05) for z in (0, 0.32)])
        rel = corners - pos
        h = np.abs(rel @ right) / (rel @ forward)
        v = np.abs(rel @ up) / (rel @ forward)
        tan_v = math.tan(math.radians(37.5))
        slack = min(tan_v * aspect - h.max(), tan_v - v.max())
        assert -1e-6 <= slack < 0.01, (aspect, slack)  # inside, and touching one edge
        assert position[1] < -2 and position[2] > 2


# -- the app on a viser server -------------------------------------------------------------------

@pytest.fixture
def viser_server():
    import viser

    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()


def make_app(server, log, **kwargs):
    from robocon.viewer.app import ViewerApp
    from robocon.viewer.model import MatchView

    return ViewerApp(server, "m.mcap", MatchView(log), **kwargs)


def test_app_seek_moves_the_bodies_and_shows_the_console(viser_server):
    app = make_app(viser_server, make_log(seconds=5))
    try:
        assert app.cursor == 0 and not app.playing and not app.loop
        app.seek(2_500_000_000)
        assert app.view.frame_at(app.cursor) == 160
        # Robot 0's body at 2.5 s: x = -2 + 0.4 * 2.5 = -1; robot 1's at y = 2 - 0.5.
        np.testing.assert_allclose(app._bodies_mesh.batched_positions[0], [-1.0, 0.0, 0.15], atol=1e-5)
        np.testing.assert_allclose(app._bodies_mesh.batched_positions[5], [0.0, 1.5, 0.15], atol=1e-5)
        np.testing.assert_allclose(app._labels[0].position, [-1.0, 0.0, 0.42], atol=1e-5)
        assert app.slider.value == 2.5
        html0 = app.console_html[0].content
        assert "hello" in html0 and "bot0.py:3" in html0 and "tick 0" in html0 and "crashed" not in html0
        assert "robot one here" in app.console_html[1].content
        assert re.findall(r"font-size:1.15em'>(-?\d+)</td>", app.score_html.content) == ["5", "0", "1", "0"]
        app.seek(SEC // 2)
        assert re.findall(r"font-size:1.15em'>(-?\d+)</td>", app.score_html.content) == ["0", "0", "1", "0"]
        app.seek(2_500_000_000)
        app.seek(3 * SEC)
        html0 = app.console_html[0].content
        assert "crashed at 3.000 s: ZeroDivisionError at bot0.py:9: division by zero" in html0
        assert "ZeroDivisionError: division by zero" in html0
        app.seek(99 * SEC)
        assert app.cursor == 5 * SEC
    finally:
        app.close()


def test_app_steps_jumps_and_plays(viser_server):
    app = make_app(viser_server, make_log(seconds=5))
    try:
        app.step_frames(1)
        assert app.cursor == STEP
        app.step_seconds(1)
        assert app.cursor == STEP + SEC
        app.step_frames(-1)
        assert app.cursor == SEC
        app.jump_event(1)
        assert app.cursor == 2 * SEC and "robot one here" in app.event_html.content
        app.robot_dropdown.value = next(k for k, z in app._robot_options.items() if z == 0)
        app.jump_event(1)
        assert app.cursor == 3 * SEC
        app.jump_event(-1)
        assert app.cursor == SEC
        app.kind_dropdown.value = "error"
        app.jump_event(-1)
        assert app.cursor == SEC and "no earlier event for robot 0" in app.event_html.content
        # Playing at 16x: half a second of wall time is 8 s of match, past the end: it stops there.
        # The ticks are the test's own: the app's playback thread, which would add the wall time
        # that passes between them (much of it on a loaded machine), is stopped first.
        app._stop.set()
        app._thread.join()
        app.seek(0)
        app.speed = 16.0
        app.toggle_play()
        assert app.playing and app.play_button.label == "Pause"
        app.advance(0.25)
        assert app.cursor == 4 * SEC and app.playing
        app.advance(0.25)
        assert app.cursor == 5 * SEC and not app.playing and app.play_button.label == "Play"
        app.loop = True
        app.toggle_play()  # from the end: starts again at 0
        app.advance(0.125)
        assert app.cursor == 2 * SEC
        app.advance(0.25)
        assert app.cursor == 0  # looped
        app.change_speed(-1)
        assert app.speed == 8.0 and app.speed_dropdown.value == "8x"
    finally:
        app.close()


def test_app_beams_and_highlights(viser_server):
    rec = see_record(1, 2_500_000_000, [SEEN_WALL, SEEN_TOKEN], [REJECTED])
    app = make_app(viser_server, make_log(seconds=5, sees=[rec]))
    try:
        # The first robot's beams by default: robot 0 has no see(); robot 1's are not shown.
        assert app.beams_dropdown.options == ("robot 0", "robot 1", "all robots")
        app.seek(3 * SEC)
        assert app._beams is None and not app._reject_labels
        app.seek(2 * SEC)
        app.beams_dropdown.value = "all robots"
        app.redraw()
        assert app._beams is None and app._bodies_mesh.batched_scales[12].tolist() == [0, 0, 0]
        app.seek(3 * SEC)
        assert app._beams is not None and app._beams.visible and app._beams.points.shape == (12, 2, 3)
        assert app._bodies_mesh.batched_scales[12][0] > 0  # token 32's halo
        assert app._markers.batched_colors[1].tolist() == [51, 255, 89]  # wall marker 3
        assert app._reject_labels[0].visible and app._reject_labels[0].text == "\u2717 45 side: occluded by token 32"
        app.beams_checkbox.value = False
        app.redraw()
        assert not app._beams.visible and not app._reject_labels[0].visible
        assert app._bodies_mesh.batched_scales[12].tolist() == [0, 0, 0]
    finally:
        app.close()


def test_app_scoreboard_says_why_and_the_final_breakdown_links_to_when(viser_server):
    from types import SimpleNamespace

    app = make_app(viser_server, make_log(seconds=5))
    try:
        app.seek(SEC)
        board = app.score_html.content
        assert re.findall(r"</span> (\d \w+)</td>", board) == ["0 yellow", "1 green", "2 red", "3 blue"]
        # The latest changes, the newest first, each with a link to its moment.
        recent = app.recent_html.content
        assert re.findall(r"data-seek='([\d.]+)'", recent) == ["1.000000", "0.500000"]
        assert "team 0 yellow +5 (0 \u2192 5): token 32 (ore) now in zone 0" in recent
        final = app.final_html.content
        assert "team 0 yellow" in final and "team 3 blue" in final
        assert "data-seek='1.000000'" in final and "token 32 (ore) in zone 0: +5 to team 0 yellow" in final
        # A click on a link types its time into the Go-to field: the server goes there and pauses.
        app.toggle_play()
        app._on_goto(SimpleNamespace(client=object(), target=SimpleNamespace(value="2.500 ")))
        assert app.cursor == 2_500_000_000 and not app.playing
        app._on_goto(SimpleNamespace(client=object(), target=SimpleNamespace(value="1:02")))
        assert app.cursor == 5 * SEC  # clamped to the match
        app._on_goto(SimpleNamespace(client=object(), target=SimpleNamespace(value="soon")))
        assert app.cursor == 5 * SEC
    finally:
        app.close()


def test_go_to_field_reads_times():
    from robocon.viewer.links import parse_goto, seek_link

    assert [parse_goto(t) for t in ("93.25", " 93.25 s", "1:33.25", "0", "", "x", "nan", "1e999")] == [
        93.25, 93.25, 93.25, 0.0, None, None, None, None]
    assert seek_link(93_250_000_000).startswith("<span data-seek='93.250000'")
    assert ">93.25 s</span>" in seek_link(93_250_000_000)
    assert "&lt;b&gt;" in seek_link(0, "<b>")


def test_app_plays_two_matches_with_ghosts_both_consoles_and_the_divergence(viser_server, tmp_path):
    from robocon.viewer.app import ViewerApp
    from robocon.viewer.compare import MatchPair
    from robocon.viewer.model import MatchView

    a = MatchView(read_match(write_match(tmp_path / "a.mcap", seconds=5)))
    b = MatchView(read_match(write_match(tmp_path / "b.mcap", seconds=5, variant=True)))
    app = ViewerApp(viser_server, "a vs b", pair=MatchPair.of(a, b, ("a.mcap", "b.mcap")))
    try:
        assert app.view is a and app.divergence_button.visible
        # The divergence (robot 0's first differing step, 97) on the event strip, a red bar.
        assert "class='divergence' x='300.1'" in app.strip_html.content  # 1.515625 s of 5 s: 303.125 - 3
        app.seek(4 * SEC)
        # Robot 0 at 4 s: x = -2 + 1.6 = -0.4 in a; its ghost at -2 + 0.6 + 0.5 * 2.5 = -0.15 in b.
        np.testing.assert_allclose(app._bodies_mesh.batched_positions[0], [-0.4, 0.0, 0.15], atol=1e-5)
        np.testing.assert_allclose(app._ghosts.batched_positions[0], [-0.15, 0.0, 0.15], atol=1e-5)
        np.testing.assert_allclose(app._ghosts.batched_positions[5], [0.0, 1.2, 0.15], atol=1e-5)  # robot 1
        # Both consoles: robot 1's line at 2 s in a's tab and in b's.
        assert "robot one here" in app.console_html[1].content and "there" not in app.console_html[1].content
        assert "robot one there" in app.other_console_html[1].content
        # The Differences panel: the first divergence, linked, and what differs at the cursor.
        panel = app.differences_html.content
        assert "First divergence at <span data-seek='1.515625'" in panel
        assert "the state hashes part in second 2 (1-2 s)" in panel
        assert "robot 1&#x27;s output differs at line 1: in a stdout &#x27;robot one here&#x27;" in panel
        assert ("At 4.00 s</div><div style='font-size:0.85em'><div>robot 0 is 0.25 m apart</div>"
                "<div>the scores are the same</div></div>") in panel
        # The scoreboard has b's column; the plot a's four teams, b's four dashed, and the cursor.
        assert app.score_html.content.count("<td style='text-align:right'>b</td>") == 1
        labels = [s.get("label") for s in app.plot.series]
        assert labels[1:5] == ["0 yellow", "1 green", "2 red", "3 blue"] and labels[5] == "0 yellow (b)"
        assert labels[-1] == "now" and all(s.get("dash") == [5, 4] for s in app.plot.series[5:9])
        # Jump to the divergence: the cursor there, paused.
        app.toggle_play()
        app.jump_divergence()
        assert app.cursor == 97 * STEP and not app.playing
        assert "At 1.52 s</div><div style='font-size:0.85em'><div>robot 0 is 1.6 mm apart</div><div>the scores" in \
            app.differences_html.content
        app.seek(5 * SEC)
        assert "b: 0 yellow wins with 5" in app.banner_html.content and app.banner_html.visible
    finally:
        app.close()


def test_app_event_strip_and_score_plot_follow_the_cursor_and_the_filters(viser_server):
    app = make_app(viser_server, make_log(seconds=5))
    try:
        assert app.strip_html.content.count("data-t=") == 6  # bars: 3 print, 1 error, 2 score
        assert [s.get("label") for s in app.plot.series] == [None, "0 yellow", "1 green", "2 red", "3 blue", "now"]
        assert app.plot.scales["x"]["range"] == (0.0, 5.0)
        app.seek(2 * SEC)
        x, *_, cursor = app.plot.data
        assert x[int(np.argmax(cursor))] == 2.0
        before = app.plot.data
        app.seek(2 * SEC + 1_000_000)  # less than 1/400 of the timeline on: the plot is not resent
        assert app.plot.data is before
        app.seek(4 * SEC)
        assert app.plot.data is not before
        app.robot_dropdown.value = next(k for k, z in app._robot_options.items() if z == 1)
        app._on_event_filter(type("E", (), {"client": object()})())
        assert app.strip_html.content.count("data-t=") == 1  # robot 1's print (no team 1 score change)
    finally:
        app.close()


def test_app_playing_fast_redoes_the_plot_cursor_as_often_in_wall_time_as_at_4x(viser_server):
    """The plot's cursor moves in steps of 1/400 of the timeline (12.5 ms of this 5 s match): at
    16x, four times fewer of them while playing, every one once paused."""
    app = make_app(viser_server, make_log(seconds=5))
    try:
        app._stop.set()
        app._thread.join()  # the ticks by hand
        app.seek(0)
        app.speed, app.playing = 16.0, True
        shown = []
        for _ in range(12):
            app.advance(0.001)  # 16 ms of match a tick at 16x
            shown.append(round(float(app.plot.data[0][int(np.argmax(app.plot.data[-1]))]), 6))
        # Redone when the cursor enters a new step of 50 ms (4 x 12.5 ms): at 16, 64, 112, 160 ms.
        assert shown == [0.016] * 3 + [0.064] * 3 + [0.112] * 3 + [0.16] * 3
        app.toggle_play()  # paused: the cursor's own time
        assert round(float(app.plot.data[0][int(np.argmax(app.plot.data[-1]))]), 6) == app.cursor / SEC == 0.192
        app.toggle_play()
        app.speed = 2.0
        app.advance(0.01)  # 20 ms at 2x: into the next step of 12.5 ms, shown at once
        assert round(float(app.plot.data[0][int(np.argmax(app.plot.data[-1]))]), 6) == 0.212
    finally:
        app.close()


def test_app_sends_a_mesh_array_only_when_it_changed_and_makes_a_console_row_once(viser_server, monkeypatch):
    from robocon.viewer.model import MatchView

    app = make_app(viser_server, make_log(seconds=5))
    try:
        # The hand-made robots drive straight on: from one frame to the next nothing turns, so only
        # the positions are sent.
        app.seek(2 * SEC)
        sent = []
        mesh = type(app._bodies_mesh)
        queue = mesh._queue_update
        monkeypatch.setattr(mesh, "_queue_update", lambda h, name, value: (sent.append(name), queue(h, name, value)))
        app.seek(2 * SEC + STEP)
        assert sent == ["batched_positions"]
        app.seek(2 * SEC + STEP)  # the same frame: nothing
        assert sent == ["batched_positions"]
        # A console line becomes HTML once while it is shown: a seek on renders only new lines.
        made = []
        entry = MatchView.console_entry
        monkeypatch.setattr(MatchView, "console_entry", lambda v, k: (made.append(k), entry(v, k))[1])
        app.seek(SEC - 1)
        app.seek(SEC)  # robot 0 printed "tick 0" at 1 s
        assert len(made) == 1 and "tick 0" in app.console_html[0].content
        assert "hello" in app.console_html[0].content
    finally:
        app.close()


def test_app_beams_follow_the_chosen_robot_and_its_camera_view_has_an_image_frame(viser_server):
    from types import SimpleNamespace

    rec = see_record(1, 2_500_000_000, [SEEN_WALL, SEEN_TOKEN], [REJECTED])
    app = make_app(viser_server, make_log(seconds=5, sees=[rec]))
    try:
        app.seek(3 * SEC)
        assert app._beams is None
        # Choosing robot 1 under Events shows its beams.
        app.robot_dropdown.value = next(k for k, z in app._robot_options.items() if z == 1)
        app._on_event_filter(SimpleNamespace(client=object()))
        assert app.beams_dropdown.value == "robot 1" and app._beams.visible
        assert app._beams.points.shape == (12, 2, 3)
        beams = app._beams
        # Robot 1's own camera: no frustum or lines from the eye (the X of the rejected marker
        # stays), the image frame at the camera, and the wall marker outlined in the image.
        app._on_camera(SimpleNamespace(client=object(), target=SimpleNamespace(value="robot 1's camera")))
        assert app._beams.points.shape == (2, 2, 3) and app._beams.colors.shape == (2, 2, 3)
        assert app._beams is beams  # the same node, given new points: none is made per see()
        assert app._camera_view is not None and app._camera_view.visible
        np.testing.assert_allclose(app._camera_view.position, [0.0, 2 - 0.2 * 3 - 0.2, 0.2], atol=1e-5)
        assert app._camera_view_outlines is not None and app._camera_view_outlines.points.shape == (4, 2, 3)
        app._on_camera(SimpleNamespace(client=object(), target=SimpleNamespace(value="overview")))
        assert not app._camera_view.visible
    finally:
        app.close()


@pytest.mark.parametrize("scores, text", [
    ({0: 18, 1: 14, 2: 24, 3: 18}, "2 red wins with 24"),
    ({0: 18, 1: 18, 2: 18, 3: 18}, "a tie at 18 between 0 yellow, 1 green, 2 red and 3 blue"),
    ({0: -1, 1: 0, 2: -1, 3: 0}, "a tie at 0 between 1 green and 3 blue"),
])
def test_who_won_in_words(scores, text):
    from robocon.viewer.model import outcome_text, scores_text

    assert outcome_text(scores) == text
    assert scores_text({0: 18, 1: 14, 2: 24, 3: 18}) == "0 yellow 18 \u00b7 1 green 14 \u00b7 2 red 24 \u00b7 3 blue 18"


def test_app_end_banner_and_console_wrapping(viser_server):
    app = make_app(viser_server, make_log(seconds=5))
    try:
        assert not app.banner_html.visible
        app.seek(5 * SEC)  # the end: the match is over
        assert app.banner_html.visible
        assert "Match over: 0 yellow wins with 5" in app.banner_html.content
        assert "0 yellow 5 \u00b7 1 green 0 \u00b7 2 red 1 \u00b7 3 blue 0" in app.banner_html.content
        app.seek(4 * SEC)
        assert not app.banner_html.visible
        # Console lines break at spaces, not inside numbers.
        assert "overflow-wrap:break-word" in app.console_html[0].content
        assert "break-all" not in app.console_html[0].content
    finally:
        app.close()
    cut = make_app(viser_server, make_log(seconds=3, truncated=True, result=False))
    try:
        cut.seek(3 * SEC)
        assert cut.banner_html.visible and "The file ends at 3.00 s" in cut.banner_html.content
    finally:
        cut.close()


def test_app_truncated_notice_and_final_result(viser_server):
    app = make_app(viser_server, make_log(seconds=3, truncated=True, result=False))
    try:
        assert "cut off" in app.header.content and "up to 3 s" in app.header.content
        assert "No final result" in app.final_html.content
    finally:
        app.close()


def test_app_live_view_extends_without_moving_the_cursor(viser_server):
    from robocon.viewer.app import ViewerApp
    from robocon.viewer.model import MatchView

    app = ViewerApp(viser_server, "m.mcap", None, live=True)
    try:
        assert app.view is None and "waiting" in app.header.content
        app.set_view(MatchView(make_log(seconds=2, truncated=True, result=False)))
        assert app.cursor == 2 * SEC and app.following and app.playing
        assert "cut off" not in app.header.content  # still being recorded: not a damaged file
        assert app.slider.max == 2.0
        app.seek(SEC)  # the user scrubs back: no longer following
        assert not app.following and not app.follow_checkbox.value
        app.set_view(MatchView(make_log(seconds=4, truncated=True, result=False)))
        assert app.cursor == SEC and app.slider.max == 4.0 and app.view.end_ns == 4 * SEC
        app.set_following(True)
        assert app.cursor == 4 * SEC and app.following
        app.set_view(MatchView(make_log(seconds=8, truncated=True, result=False)))
        assert app.cursor == 7 * SEC  # more than 2 s behind: catches up to a second before the end
        app.advance(2.0)
        assert app.cursor == 8 * SEC and app.playing  # waits at the newest time for more
        app.toggle_play()  # pausing stops following
        assert not app.playing and not app.following
        app.set_view(MatchView(make_log(seconds=10)), final=True)
        assert app.cursor == 8 * SEC and not app.live
    finally:
        app.close()


# -- serve(), the port and live mode -------------------------------------------------------------

def test_import_does_not_import_the_engine():
    code = "import sys, robocon.viewer; print(sorted(m for m in sys.modules if m.startswith('robocon.engine')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_port_in_use_is_a_one_line_error_naming_it(tmp_path):
    from robocon.viewer import ViewerError, serve, start_live

    path = write_match(tmp_path / "m.mcap", seconds=2)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        for start in (lambda: serve(path, "127.0.0.1", port, ready=pytest.fail),
                      lambda: start_live(path, "127.0.0.1", port, ready=pytest.fail)):
            with pytest.raises(ViewerError) as err:
                start()
            assert str(err.value) == (f"port {port} on 127.0.0.1 is in use; choose another with --port "
                                      "(or --port 0 for any free port)")


def test_bad_file_is_a_viewer_error(tmp_path):
    from robocon.viewer import ViewerError, serve

    with pytest.raises(ViewerError, match="nothere.mcap: cannot read"):
        serve(tmp_path / "nothere.mcap", port=0, ready=pytest.fail)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"hello, not a match")
    with pytest.raises(ViewerError) as err:
        serve(junk, port=0, ready=pytest.fail)
    assert "junk.mcap" in str(err.value) and "\n" not in str(err.value)


def test_serve_on_port_zero_serves_the_page_and_stops(tmp_path):
    from robocon.viewer import serve

    path = write_match(tmp_path / "m.mcap", seconds=2)
    urls, stop, errors = [], threading.Event(), []

    def run():
        try:
            serve(path, port=0, ready=urls.append, stop=stop)
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not urls and not errors and time.monotonic() < deadline:
        time.sleep(0.01)
    assert not errors and len(urls) == 1
    url = urls[0]
    assert url.startswith("http://127.0.0.1:") and int(url.rsplit(":", 1)[1]) > 0
    with urllib.request.urlopen(url, timeout=10) as page:
        assert page.status == 200 and b"<html" in page.read().lower()
    stop.set()
    thread.join(timeout=10)
    assert not thread.is_alive()
    with socket.socket() as again:  # the port is free again
        again.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        again.bind(("127.0.0.1", int(url.rsplit(":", 1)[1])))


def test_ctrl_c_shuts_down_cleanly(tmp_path):
    path = write_match(tmp_path / "m.mcap", seconds=2)
    code = f"from robocon.viewer import serve; serve({str(path)!r}, port=0, ready=lambda u: print(u, flush=True))"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = proc.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:")
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 0 and out == "" and err == ""


def test_live_viewer_follows_a_growing_file(tmp_path):
    from robocon.viewer import start_live

    path = tmp_path / "live.mcap"
    path.write_bytes(b"an older match of the same name")  # must not be shown
    urls = []
    live = start_live(path, "127.0.0.1", 0, ready=urls.append)
    try:
        live._closed.set()  # drive the polls by hand
        live._thread.join(timeout=5)
        assert urls == [live.url] and live.app.view is None
        assert live.poll() is False and live.app.view is None  # only the stale file so far
        write_match(path, seconds=6, finish=False, until=2)
        assert live.poll() is False
        assert live.app.view.end_ns == 2 * SEC and live.app.following
        assert "recording" in live.app.header.content
        assert live.poll() is False  # unchanged: not read again
        # The user pauses (live playback runs at 1x in its own thread) and scrubs back to 1 s.
        live.app.toggle_play()
        assert not live.app.playing
        live.app.seek(SEC)
        (tmp_path / "live.mcap.partial").unlink()
        write_match(path, seconds=6, finish=False, until=4)
        live.poll()
        assert live.app.view.end_ns == 4 * SEC and live.app.cursor == SEC
        (tmp_path / "live.mcap.partial").unlink()
        write_match(path, seconds=6, finish=True)
        assert live.poll() is True
        assert live.app.view.end_ns == 6 * SEC and not live.app.live and live.app.cursor == SEC
        assert live.app.view.log.complete and "recording finished" in live.app.header.content
    finally:
        live._closed.clear()
        live.close()


def test_strip_bin_starts_agree_with_binning_each_time():
    # The strip finds where each bin's marks begin by bisection; it must agree with binning every
    # time one by one, for times inside, before and after the strip and near 2**63.
    from robocon.viewer import panels as P

    rng = np.random.default_rng(5)
    cases = [(np.sort(rng.integers(-10 * SEC, 200 * SEC, n)), 0, 180 * SEC) for n in (1, 2, 7, 1000, 50_000)]
    cases += [(np.array([0, 0, 0, 5, 5, 2**63 - 1], np.int64), 0, 10), (np.array([-2**63, 2**62], np.int64), 3, 1)]
    for times, lo, span in cases:
        bins = P._strip_bin(times, lo, span)
        want = np.searchsorted(bins, np.arange(P.STRIP_BINS + 1), "left")
        np.testing.assert_array_equal(P._bin_starts(times, lo, span), want)
