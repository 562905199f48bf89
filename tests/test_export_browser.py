"""The exported demo in a real headless Chromium (Debian's /usr/bin/chromium, driven by Playwright),
opened from file:// with the network off and every non-file request refused and counted.

It waits for the canvas and checks it is not blank; scrubs with the mouse on the time slider to two
times and checks that the pixels changed where each robot was and went (the page's own projection
of the poses MatchView gives for those times) and not where nothing moves; checks that the
scoreboard changes at the demo's first score change and a console line appears at the time it
was printed, not a nanosecond before; drives the keyboard shortcuts; and compares the page's
answers (frame, scores, console lengths, robot states, next event) with MatchView's at many times.
A hand-made match cut off after 4 s shows where it ends, and its crash at 3 s in the console at
3 s, traceback highlighted. Skipped only when /usr/bin/chromium is absent.
"""

from __future__ import annotations

import contextlib
import random

import numpy as np
import pytest

from robocon.formats.reader import read_match
from robocon.viewer.export import export_file
from robocon.viewer.model import MatchView
from test_viewer import write_match
from test_viewer_browser import ARGS, CHROMIUM, WAIT_S, box_diff, png, pytestmark, settled_screenshot  # noqa: F401

SEC = 1_000_000_000


@pytest.fixture(scope="module")
def exported(demo_mcap, tmp_path_factory):
    """(path of the exported demo page, the demo's MatchView)."""
    page = export_file(demo_mcap, tmp_path_factory.mktemp("export") / "demo.html")
    return page, MatchView(read_match(demo_mcap))


@contextlib.contextmanager
def opened(path):
    """A page open in Chromium from file://, offline; yields (page, refused requests). Fails if
    the page raised an error."""
    from playwright.sync_api import sync_playwright

    refused = []

    def route(request_route):
        url = request_route.request.url
        if url.startswith("file://"):
            request_route.continue_()
        else:
            refused.append(url)
            request_route.abort()

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            context = browser.new_context(viewport={"width": 1400, "height": 860}, offline=True)
            context.route("**/*", route)
            pg = context.new_page()
            pg.set_default_timeout(WAIT_S * 1000)  # every wait is for a condition; generous under load
            errors = []
            pg.on("pageerror", lambda e: errors.append(str(e)))
            pg.goto(path.as_uri())
            pg.wait_for_function("window.robocon && window.robocon.match !== undefined")
            pg.locator("#scene").wait_for(state="visible")
            yield pg, refused
            assert not errors, errors
        finally:
            browser.close()


@pytest.fixture
def page(exported):
    """The exported demo open in Chromium, offline; yields (page, view, refused requests)."""
    path, view = exported
    with opened(path) as (pg, refused):
        yield pg, view, refused


def state(pg) -> dict:
    return pg.evaluate("robocon.state()")


def seek(pg, t_ns: int) -> None:
    pg.evaluate(f"robocon.seek({int(t_ns)})")


def robot_bodies(view):
    return [b for b, body in enumerate(view.bodies) if body.kind == "robot"]


def test_the_page_plays_offline_and_scrubbing_moves_the_robots(page):
    pg, view, refused = page
    canvas = pg.locator("#scene").bounding_box()
    assert canvas["width"] > 500 and canvas["height"] > 500
    first = settled_screenshot(pg)
    x0, y0 = int(canvas["x"]), int(canvas["y"])
    region = first[y0:y0 + int(canvas["height"]), x0:x0 + int(canvas["width"])]
    assert region.std() > 10 and len(np.unique(region.reshape(-1, 3), axis=0)) > 50, "blank canvas"
    for text in ("demo.mcap", "180 s match", "seed 0", "Robot 0", "Robot 3", "team 2", "Vision beams"):
        assert pg.get_by_text(text).count() >= 1, text

    # Scrub: click the slider at two places along its track. The beams are off, so that what
    # changes is the bodies (a rejected marker's label can reach above the wall it is on).
    pg.uncheck("#beams")
    shots, times = [], []
    for fraction in (0.25, 0.6):
        track = pg.locator("#slider").bounding_box()
        pg.mouse.click(track["x"] + fraction * track["width"], track["y"] + track["height"] / 2)
        pg.wait_for_function(f"Math.abs(robocon.state().t - {fraction} * robocon.match.end) < 5e9")
        times.append(state(pg)["t"])
        shots.append(settled_screenshot(pg))
    assert 40 * SEC < times[0] < 50 * SEC and 100 * SEC < times[1] < 115 * SEC
    assert state(pg)["frame"] == view.frame_at(times[1])

    moved = 0
    for b in robot_bodies(view):
        before, after = view.poses[view.frame_at(times[0]), b], view.poses[view.frame_at(times[1]), b]
        if np.hypot(*(after[:2] - before[:2])) < 0.4:
            continue  # this robot is (nearly) where it was
        moved += 1
        for x, y, _ in (before, after):
            centre = [round(v) for v in pg.evaluate(f"robocon.project([{x}, {y}, 0.12])")]
            assert box_diff(shots[0], shots[1], centre, half=10) > 20, (b, centre)
    assert moved >= 2
    # Beyond the north wall, where nothing moves, nothing changed.
    still = [round(v) for v in pg.evaluate("robocon.project([-2.0, 3.6, 0.0])")]
    assert canvas["y"] < still[1] < canvas["y"] + canvas["height"]
    assert box_diff(shots[0], shots[1], still, half=8) < 3
    assert refused == []


def test_scoreboard_and_console_change_at_their_times(page):
    pg, view, _ = page
    # The demo's first score change.
    changes = np.flatnonzero((np.diff(view.score_values, axis=0) != 0).any(axis=1))
    k = int(changes[0]) + 1
    t_score = int(view.score_times[k])
    before, after = view.score_values[k - 1].tolist(), view.score_values[k].tolist()
    assert before != after

    def scoreboard():
        return [int(pg.locator(f"#scoreboard tr[data-team='{team}'] .points").inner_text()) for team in range(4)]

    seek(pg, t_score - 1)
    assert scoreboard() == before
    seek(pg, t_score)
    assert scoreboard() == after

    # A line robot 2 printed, in robot 2's console from the moment it was printed.
    line = next(c for c in view.console_lines(2) if c.stream == "stdout" and c.t_ns > 10 * SEC)
    pg.get_by_role("tab", name="Robot 2").click()
    console = pg.locator("#console")
    seek(pg, line.t_ns - 1)
    assert line.text not in console.inner_text()
    seek(pg, line.t_ns)
    text = console.inner_text()
    assert line.text in text and line.where in text and f"{line.t_ns / 1e9:.3f}" in text
    assert "robot 2" in text and "running" in text


def test_keyboard_and_buttons_drive_the_timeline(page):
    pg, view, _ = page
    pg.locator("#scene").click(position={"x": 300, "y": 40})  # focus the page, not a control
    pg.keyboard.press("Home")
    assert state(pg)["t"] == 0
    pg.keyboard.press("ArrowRight")
    assert state(pg)["t"] == 15_625_000
    pg.keyboard.press("Shift+ArrowRight")
    assert state(pg)["t"] == 15_625_000 + SEC
    pg.keyboard.press("N")
    t = state(pg)["t"]
    assert t == view.next_mark(15_625_000 + SEC)
    assert pg.locator("#event-text").inner_text().startswith(f"{t / 1e9:.3f} s")
    pg.keyboard.press("P")
    assert state(pg)["t"] == view.prev_mark(t)
    pg.keyboard.press("ArrowUp")
    assert state(pg)["speed"] == 2
    pg.keyboard.press("End")
    assert state(pg)["t"] == 180 * SEC
    pg.keyboard.press("B")
    assert state(pg)["beams"] is False
    options = pg.locator("#speed option").all_inner_texts()
    assert options[0] == "0.1x" and options[-1] == "16x"
    pg.get_by_role("button", name="Play").click()  # at the end: plays again from the start
    pg.wait_for_function("robocon.state().playing && robocon.state().t > 2e8")
    pg.keyboard.press(" ")
    assert state(pg)["playing"] is False


def test_the_page_answers_as_matchview_does(page):
    pg, view, _ = page
    rng = random.Random(13)
    times = [0, 1, view.end_ns] + [rng.randrange(0, view.end_ns) for _ in range(40)]
    times += [int(t) for t in view.score_times[::97]] + [c.t_ns for c in view.console_lines(0)]
    answers = pg.evaluate("""(times) => times.map((t) => {
        const m = robocon.match;
        return [m.frameAt(t), m.scoreAt(t), m.zones.map((z) => m.consoleCount(z, t)),
                m.zones.map((z) => m.robotState(z, t).status), m.nextMark(t, null, null), m.prevMark(t, 1, "see"),
                m.zones.map((z) => { const s = m.latestSee(z, t); return s ? s.t : null; })];
    })""", times)
    for t, (frame, scores, counts, statuses, next_mark, prev_see, sees) in zip(times, answers):
        assert frame == view.frame_at(t), t
        assert scores == [view.score_at(t)[team] for team in range(4)], t
        assert counts == [view.console_count(z, t) for z in view.zones], t
        assert statuses == [view.robot_state(z, t).status for z in view.zones], t
        assert next_mark == view.next_mark(t) and prev_see == view.prev_mark(t, 1, "see"), t
        expected = [view.latest_see(z, t) for z in view.zones]
        assert sees == [None if r is None else r.t_capture for r in expected], t


def test_a_crash_and_a_cut_off_file_show_where_they_happen(tmp_path):
    """The hand-made match of test_viewer, cut after its 4th second: robot 0 crashes at 3 s."""
    partial = write_match(tmp_path / "m.mcap", seconds=10, finish=False, until=4)
    with opened(export_file(partial, tmp_path / "m.html")) as (pg, refused):
        notice = "This match file is cut off: it shows the match up to 4 s (of 10 s), its last complete second."
        assert pg.get_by_text(notice).is_visible()
        assert "the recording ends at 4.00 s" in pg.locator("#time").inner_text()
        assert "truncated \u2014 recorded until 4.00 s" in pg.locator("#header").inner_text()
        seek(pg, 3 * SEC - 1)
        assert pg.locator("#console .crash").count() == 0
        assert "running" in pg.locator("#console .console-head").inner_text()
        seek(pg, 3 * SEC)
        crash = pg.locator("#console .crash")
        assert crash.inner_text().startswith(
            "\u26a0 crashed at 3.000 s: ZeroDivisionError at bot0.py:9: division by zero")
        assert "line 9" in crash.locator("pre").inner_text()
        assert "status-crashed" in pg.get_by_role("tab", name="Robot 0").get_attribute("class")
        assert "status-crashed" not in (pg.get_by_role("tab", name="Robot 1").get_attribute("class") or "")
        traceback = pg.locator("#console .line.traceback")
        assert traceback.count() == 2 and traceback.first.inner_text().endswith("Traceback (most recent call last):")
        assert traceback.first.evaluate("(e) => getComputedStyle(e).color") == "rgb(255, 107, 107)"
        pg.keyboard.press("End")
        assert state(pg)["t"] == 4 * SEC
    assert refused == []
