"""The exported demo in a real headless Chromium (Debian's /usr/bin/chromium, driven by Playwright),
opened from file:// with the network off and every non-file request refused and counted.

It waits for the canvas and checks it is not blank; scrubs with the mouse on the time slider to two
times and checks that the pixels changed where each robot was and went (the page's own projection
of the poses MatchView gives for those times) and not where nothing moves; checks that the
scoreboard changes at the demo's first score change and a console line appears at the time it
was printed, not a nanosecond before; drives the keyboard shortcuts; and compares the page's
answers (frame, scores, console lengths, robot states, next event) with MatchView's at many times.
A hand-made match cut off after 4 s shows where it ends, and its crash at 3 s in the console at
3 s, traceback highlighted. The whole hand-made match, at a laptop's 1366x768, tells its story as the
live viewer does: the event strip's six bars (a click goes to robot 1's print at 2 s; the Events
filters pick a robot's bars and dim the other kinds), the score plot (a click at 3/4 of it goes to
7.5 s and its red cursor is drawn there), the latest score changes with why (a click on one goes to
it), the teams named as the CLI names them, and at the end a banner with the winner, in sight. A
long console line with numbers wraps at its spaces, never inside a number.
Skipped only when /usr/bin/chromium is absent.
"""

from __future__ import annotations

import contextlib
import random
import re

import numpy as np
import pytest

from robocon.formats.reader import read_match
from robocon.formats.records import LogLine
from robocon.viewer import panels as P
from robocon.viewer.export import export_file, export_html
from robocon.viewer.model import MatchView, outcome_text
from test_viewer import STEP, make_log, write_match
from test_viewer_browser_story import in_view
from test_viewer_browser import ARGS, CHROMIUM, WAIT_S, box_diff, png, pytestmark, settled_screenshot  # noqa: F401

SEC = 1_000_000_000


@pytest.fixture(scope="module")
def exported(demo_mcap, tmp_path_factory):
    """(path of the exported demo page, the demo's MatchView)."""
    page = export_file(demo_mcap, tmp_path_factory.mktemp("export") / "demo.html")
    return page, MatchView(read_match(demo_mcap))


@contextlib.contextmanager
def opened(path, width=1400, height=860):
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
            context = browser.new_context(viewport={"width": width, "height": height}, offline=True)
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


def bar_times(pg) -> list[str]:
    return sorted(pg.locator("#strip rect[data-t]").evaluate_all("(rs) => rs.map((r) => r.dataset.t)"))


def test_the_story_strip_plot_score_causes_and_end_banner(tmp_path):
    """The hand-made 10 s match: prints at 20 us, 1 s (robot 0) and 2 s (robot 1), robot 0's crash
    at 3 s, team 2's left-zone point at 0.5 s and team 0's five for ore 32 at 1 s."""
    page = export_file(write_match(tmp_path / "m.mcap", seconds=10), tmp_path / "m.html")
    with opened(page, 1366, 768) as (pg, refused):
        assert pg.locator("#beams-of").input_value() == "0"  # the first robot's beams
        # The strip: a bar per robot's lane per run of marks, as the live viewer's strip has them.
        assert bar_times(pg) == ["0.000020", "0.500000", "1.000000", "1.000000", "2.000000", "3.000000"]
        assert pg.locator("#strip-rows").inner_text().split() == ["print", "see()", "error", "score"]
        assert not pg.locator("#banner").is_visible()  # not over yet
        robot1 = pg.locator("#strip rect[data-t='2.000000']").bounding_box()
        assert robot1["width"] >= 2, robot1  # a lone mark is wide enough to see and to hit
        # A click a few pixels beside the bar still goes to its mark.
        pg.mouse.click(robot1["x"] + robot1["width"] + 2, robot1["y"] + robot1["height"] / 2)
        assert state(pg)["t"] == 2 * SEC
        assert "robot one here" in pg.get_by_role("tab", name="Robot 1").evaluate(
            "(tab) => { tab.click(); return new Promise((r) => requestAnimationFrame(() => "
            "r(document.getElementById('console').innerText))); }")
        # The Events filters: robot 1's bars only, filling its rows; a kind chosen dims the others.
        pg.select_option("#event-robot", "1")
        pg.wait_for_function("document.querySelectorAll('#strip rect[data-t]').length === 1")
        assert bar_times(pg) == ["2.000000"]
        assert pg.locator("#strip rect[data-t]").get_attribute("height") == "10"
        pg.select_option("#event-kind", "see")
        pg.wait_for_function("document.querySelector('#strip g[data-kind=print]').getAttribute('opacity') === '0.25'")
        assert pg.locator("#strip g[data-kind=see]").get_attribute("opacity") == "1"
        pg.select_option("#event-robot", "all")
        pg.select_option("#event-kind", "")
        pg.wait_for_function("document.querySelectorAll('#strip rect[data-t]').length === 6")
        # The beams: the first robot's by default; choosing a robot under Events shows its beams,
        # unless every robot's are asked for.
        assert pg.locator("#beams-of").input_value() == "1"  # robot 1, chosen under Events above
        pg.select_option("#beams-of", "all")
        pg.select_option("#event-robot", "0")
        assert pg.locator("#beams-of").input_value() == "all"
        pg.select_option("#event-robot", "all")

        # The score plot: a step line per team; a click at 3/4 of it goes to 7.5 s of 10 s.
        assert pg.locator("#plot polyline").count() == 4
        plot = pg.locator("#plot").bounding_box()
        pg.mouse.click(plot["x"] + 0.75 * plot["width"], plot["y"] + plot["height"] / 2)
        assert abs(state(pg)["t"] - 7.5 * SEC) < 0.05 * SEC, state(pg)["t"]
        assert state(pg)["playing"] is False
        pg.mouse.move(5, 5)
        shot = settled_screenshot(pg)
        area = shot[int(plot["y"]) + 1:int(plot["y"] + plot["height"]) - 1, int(plot["x"]):int(plot["x"] + plot["width"])]
        red = np.abs(area - np.array([224, 49, 49])).sum(axis=2) < 60  # the cursor, #e03131
        columns = np.flatnonzero(red.sum(axis=0) > 0.8 * area.shape[0])
        assert len(columns) and abs(columns.mean() - 0.75 * plot["width"]) < 3, (columns, plot)

        # The latest score changes, the newest first, each saying why; a click on one goes there.
        recent = pg.locator("#recent").inner_text().splitlines()
        assert recent == [
            "1.00 s team 0 yellow +5 (0 \u2192 5): token 32 (ore) now in zone 0, now controlled by robot 0",
            "0.50 s team 2 red +1 (0 \u2192 1): robot 2 has been entirely outside its zone (the left-zone point)"]
        pg.locator("#recent [data-seek]").last.click()
        assert state(pg)["t"] == SEC // 2
        pg.wait_for_function("document.getElementById('recent').innerText.split('\\n').length === 1")
        assert pg.locator("#recent").inner_text().startswith("0.50 s team 2 red +1")
        seek(pg, SEC // 2 - 1)
        assert pg.locator("#recent").inner_text() == "no score change yet"
        # The teams as the CLI names them.
        names = pg.locator("#scoreboard tr td:first-child").all_inner_texts()
        assert [n.strip() for n in names] == ["0 yellow", "1 green", "2 red", "3 blue"]

        # The end: a banner with the winner over the arena, in sight, and the final result open.
        pg.locator("#scene").click(position={"x": 300, "y": 300})
        pg.keyboard.press("End")
        assert state(pg)["t"] == 10 * SEC
        banner = pg.locator("#banner")
        banner.wait_for(state="visible")
        assert banner.inner_text().splitlines() == ["Match over: 0 yellow wins with 5",
                                                    "0 yellow 5 \u00b7 1 green 0 \u00b7 2 red 1 \u00b7 3 blue 0"]
        for width, height in ((1366, 768), (1920, 1080)):
            pg.set_viewport_size({"width": width, "height": height})
            assert in_view(pg, banner), (width, height)
        assert pg.locator("#final").get_attribute("open") is not None
        assert "token 32 (ore) in zone 0: +5 to team 0 yellow" in pg.locator("#final").inner_text()
        pg.keyboard.press("ArrowLeft")
        banner.wait_for(state="hidden")
    assert refused == []


def test_the_demo_tells_its_story(page):
    """The demo's strip has the bars the live viewer's has, and its end banner names the winner."""
    pg, view, _ = page
    bars = P.strip_bars(view, view.start_ns, view.end_ns)
    assert len(bars) > 100
    assert bar_times(pg) == sorted(f"{b.t_ns / 1e9:.6f}" for b in bars)
    seek(pg, view.end_ns)
    assert pg.locator("#banner").inner_text().splitlines()[0] == f"Match over: {outcome_text(view.final.all_scores())}"
    shown = pg.locator("#recent").inner_text().splitlines()
    assert shown == [f"{e.t_ns / 1e9:.2f} s {e.text}" for e in view.score_events_upto(view.end_ns, 4)]


# Printed positions, as a student's program prints them; each number must stay on one line.
LONG_LINE = ("pushing it via (-1.10, 0.38), (-2.80, 0.38) after (-0.3 / 8, 1.10) then (12.345, -6.789), "
             "(-0.75, -0.74), (2.125, -1.875), (0.333, 1.667), (-2.50, 0.0625) and back")
NUMBERS = re.findall(r"-?[\d.]*\d", LONG_LINE)


def test_console_lines_wrap_at_spaces_not_inside_numbers(tmp_path):
    log = make_log(seconds=3)
    log.logs = sorted(log.logs + [LogLine(SEC // 2, 1, "stdout", LONG_LINE, "bot1.py", 12)], key=lambda line: line.t_ns)
    page = tmp_path / "m.html"
    page.write_text(export_html(log, "m.mcap"), encoding="utf-8")
    with opened(page, 1366, 768) as (pg, _):
        pg.get_by_role("tab", name="Robot 1").click()
        seek(pg, SEC)
        line = pg.locator("#console .line", has_text="pushing it via")
        # For each number: how many lines it is drawn on; and how many lines the whole text takes.
        measure = """(row, breakAll) => {
            if (breakAll) row.style.wordBreak = "break-all";
            const node = [...row.childNodes].find((n) => n.nodeType === 3 && n.data.includes("pushing"));
            const lines = (a, b) => { const r = document.createRange(); r.setStart(node, a); r.setEnd(node, b);
                                      return new Set([...r.getClientRects()].map((x) => Math.round(x.top))).size; };
            const numbers = [...node.data.matchAll(/-?[\\d.]*\\d/g)].map((m) => lines(m.index, m.index + m[0].length));
            return {whole: lines(0, node.data.length), numbers};
        }"""
        shown = line.evaluate(measure, False)
        assert shown["whole"] >= 4, shown  # the line is long enough to wrap in the console, three times
        assert shown["numbers"] == [1] * len(NUMBERS), shown  # no number is drawn across two lines
        # The check can fail: wrapped anywhere (word-break: break-all, as the page once had it),
        # the same line is broken inside a number.
        assert max(line.evaluate(measure, True)["numbers"]) == 2


def test_a_page_of_two_matches_draws_b_as_ghosts_and_jumps_to_where_they_part(tmp_path):
    """test_viewer's match a and b (robot 0 faster after 1.5 s: at 4 s it is at x -0.4 in a and
    -0.15 in b; robot 1 prints "robot one there" at 2 s in b): b's robot 0 is drawn where b has it,
    the strip's red mark and the Jump button go to 1.515625 s, the Differences panel says what
    differs at the cursor, b's consoles have tabs of their own and the scoreboard a column for b."""
    a, b = write_match(tmp_path / "a.mcap", seconds=5), write_match(tmp_path / "b.mcap", seconds=5, variant=True)
    shots = {}
    for name, other in (("one", None), ("two", b)):
        with opened(export_file(a, tmp_path / f"{name}.html", other), 1366, 768) as (pg, refused):
            pg.uncheck("#labels-on")
            seek(pg, 4 * SEC)
            shots[name] = settled_screenshot(pg)
            # Beyond the nose of a's robot 0 (x -0.4 + 0.2) and within b's (x -0.15 +- 0.2).
            shots["at"] = [round(v) for v in pg.evaluate("robocon.project([-0.1, 0.0, 0.12])")]
            if other is None:
                assert pg.locator("#differences").count() == 0
                continue
            assert state(pg)["otherFrame"] == 4 * 64 and state(pg)["otherScores"] == [5, 0, 1, 0]
            assert pg.locator("#at-head").inner_text() == "At 4.00 s"
            assert pg.locator("#at-lines").inner_text().splitlines() == ["robot 0 is 0.25 m apart",
                                                                        "the scores are the same"]
            assert pg.locator("#scoreboard tr.ab").inner_text().split() == ["a", "b"]
            # The divergence on the strip: a click on it goes there.
            mark = pg.locator("#strip rect.divergence")
            assert mark.get_attribute("data-t") == "1.515625"
            pg.locator("#strip").scroll_into_view_if_needed()  # the panel scrolled down to the Labels box
            box = mark.bounding_box()
            pg.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
            assert state(pg)["t"] == 97 * STEP
            # What differs there: the 16-step sample at or before it, drawn on the next frame.
            pg.wait_for_function("document.getElementById('at-head').textContent === 'At 1.50 s'")
            seek(pg, 4 * SEC)
            pg.get_by_role("button", name="Jump to divergence").click()
            assert state(pg)["t"] == 97 * STEP and state(pg)["playing"] is False
            # b's console: robot 1's own line at 2 s.
            pg.get_by_role("tab", name="b 1").click()
            seek(pg, 2 * SEC)
            console = pg.locator("#console").inner_text()
            assert "robot 1 (b)" in console and "robot one there" in console and "robot one here" not in console
            pg.get_by_role("tab", name="Robot 1").click()
            pg.wait_for_function("document.getElementById('console').innerText.includes('robot one here')")
            seek(pg, 5 * SEC)
            assert "b: 0 yellow wins with 5" in pg.locator("#banner").inner_text()
        assert refused == []
    # b's robot 0, drawn see-through, where only b has it.
    assert box_diff(shots["one"], shots["two"], shots["at"], half=6) > 8


def test_the_robot_camera_view_frames_the_cameras_whole_image_at_its_own_aspect(tmp_path):
    """Robot 1's see() at 2.5 s took a 640 x 480 image (fx = fy = 463): in its camera view the
    page frames that image, 4:3 in a canvas of another shape, its corner where the corner pixel's
    ray meets the screen, and shades what lies outside it."""
    from test_viewer import SEEN_WALL, see_record

    log = make_log(seconds=5, sees=[see_record(1, 2_500_000_000, [SEEN_WALL])])
    page = tmp_path / "m.html"
    page.write_text(export_html(log, "m.mcap"), encoding="utf-8")
    with opened(page, 1366, 768) as (pg, _):
        seek(pg, 3 * SEC)
        assert not pg.locator("#image-frame").is_visible()
        pg.select_option("#camera", "robot/1")
        frame = pg.locator("#image-frame")
        frame.wait_for(state="visible")
        box, canvas = frame.bounding_box(), pg.locator("#scene").bounding_box()
        assert canvas["width"] / canvas["height"] < 4 / 3  # narrower than the image: its width fits
        assert abs(box["width"] - canvas["width"]) < 1.5 and abs(box["width"] / box["height"] - 4 / 3) < 0.01
        assert abs(box["y"] + box["height"] / 2 - (canvas["y"] + canvas["height"] / 2)) < 1.5
        # Robot 1 at 3 s: at (0, 1.4) heading south; its lens 0.2 m ahead and up, at (0, 1.2, 0.2).
        # Pixel (0, 0)'s ray: forward (south) + 320/463 to its left (east) + 240/463 up.
        corner = pg.evaluate(f"robocon.project([{320 / 463}, 0.2, {0.2 + 240 / 463}])")
        assert abs(corner[0] - box["x"]) < 2 and abs(corner[1] - box["y"]) < 2, (corner, box)
        # Above the image, within the canvas: shaded.
        shot = settled_screenshot(pg)
        band = shot[int(canvas["y"]) + 2:int(box["y"]) - 4, int(canvas["x"]) + 10:int(canvas["x"] + canvas["width"]) - 10]
        assert band.size and band.mean() < 60, band.mean()
        pg.select_option("#camera", "overview")
        frame.wait_for(state="hidden")
