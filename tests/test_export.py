"""`robocon export`: a match file as one offline HTML page (issue 13).

The page's data is checked against the hand-made match of test_viewer (numbers worked out there
by hand) and against MatchView; the page itself for being one self-contained file (nothing
fetched, no script or style from anywhere), for keeping untrusted text as text, and for being
the same bytes for the same match file. The page playing in a browser is test_export_browser.
"""

from __future__ import annotations

import base64
import json
import math
import subprocess
import sys
import zlib
from dataclasses import replace
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from robocon.cli import cli
from robocon.formats.reader import read_match
from robocon.formats.records import LogLine, Result
from robocon.formats.writer import MatchWriter
from robocon.viewer import geometry as G
from robocon.viewer import panels as P
from robocon.viewer.export import MAX_PRINTED_LINES, Gap, default_output, export_file, export_html, page_data, \
    thin_logs
from robocon.viewer.model import MatchView
from test_viewer import REJECTED, SEC, SEEN_TOKEN, SEEN_WALL, STEP, make_log, robot_poses, scene, see_record, \
    write_match


class Page(HTMLParser):
    """The elements of a page: (tag, attrs) in order, and the text of each script element."""

    def __init__(self, text: str):
        super().__init__()
        self.elements: list[tuple[str, dict]] = []
        self.scripts: list[tuple[dict, str]] = []
        self._script = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        self.elements.append((tag, dict(attrs)))
        if tag == "script":
            self._script = (dict(attrs), [])

    def handle_data(self, data):
        if self._script is not None:
            self._script[1].append(data)

    def handle_endtag(self, tag):
        if tag == "script" and self._script is not None:
            self.scripts.append((self._script[0], "".join(self._script[1])))
            self._script = None

    def inflated(self, element_id: str) -> bytes:
        return zlib.decompress(base64.b64decode(next(text for attrs, text in self.scripts
                                                     if attrs.get("id") == element_id).strip()))

    def data(self) -> dict:
        return json.loads(self.inflated("robocon-data"))

    def arrays(self) -> dict[str, np.ndarray]:
        raw = self.inflated("robocon-arrays")
        out = {}
        for name, entry in self.data()["arrays"].items():
            dtype = np.dtype({"f4": "<f4", "f8": "<f8", "i4": "<i4", "u1": "u1"}[entry["dtype"]])
            count = int(np.prod(entry["shape"]))
            out[name] = np.frombuffer(raw, dtype, count, entry["offset"]).reshape(entry["shape"])
        return out


# -- what the page holds ---------------------------------------------------------------------------

def test_the_page_holds_every_pose_of_every_step_exactly(tmp_path):
    view = MatchView(make_log(seconds=3))
    page = Page(export_html(view.log, "m.mcap"))
    arrays, data = page.arrays(), page.data()
    assert arrays["times"].tolist() == [k * STEP for k in range(3 * 64 + 1)]
    poses = arrays["poses"]  # body-major: [body, (x, y, theta), step]
    assert poses.shape == (4, 3, 193)
    # Robot 0 drives east from (-2, 0) at 0.4 m/s: at step 64 (1 s) it is at (-1.6, 0).
    assert poses[0, :, 64].tolist() == pytest.approx([-1.6, 0.0, 0.0], abs=1e-6)
    assert poses[1, :, 128].tolist() == pytest.approx([0.0, 1.6, -math.pi / 2], abs=1e-6)
    np.testing.assert_array_equal(poses.transpose(2, 0, 1), view.poses)
    assert data["start"] == 0 and data["end"] == 3 * SEC and data["complete"] is True


def test_the_page_holds_the_viewers_boxes_and_arena():
    view = MatchView(make_log(seconds=1))
    arrays, data = (lambda p: (p.arrays(), p.data()))(Page(export_html(view.log, "m.mcap")))
    inst = G.build_instances(view.scene)
    np.testing.assert_array_equal(arrays["inst_body"], inst.body)
    np.testing.assert_array_equal(arrays["inst_colour"], inst.colour)
    np.testing.assert_allclose(arrays["inst_offset"][:, :3], inst.offset, atol=1e-6)
    # Floor, ground, four walls, two zones; then a border and a body per wall marker (2 markers).
    assert arrays["static_scale"].shape == (8 + 4, 3)
    assert arrays["static_scale"][0].tolist() == pytest.approx([6.0, 6.0, 0.02])
    zone0 = arrays["static_offset"][6]
    assert zone0[:3].tolist() == pytest.approx([-2.75, 0.0, 0.002])  # zone 0's rect: x -3..-2.5, y -1..1
    assert arrays["static_colour"][6].tolist() == [255, 214, 0]  # yellow (1.0, 0.84, 0.0)
    # The wall markers face +x (yaw 0) on the west wall, with their codes as labels.
    assert data["scene"]["marker_codes"] == [0, 3] and data["scene"]["marker_first"] == 8
    assert arrays["static_offset"][8:, 3].tolist() == pytest.approx([0, 0, 0, 0], abs=1e-6)
    assert [m["text"] for m in data["scene"]["marker_labels"]] == ["0", "3"]
    assert [b["label"] for b in data["scene"]["bodies"]] == ["robot 0", "robot 1", "32", "45"]


def test_the_page_holds_each_see_with_its_beams_reasons_and_what_it_saw():
    rec = see_record(1, 2 * SEC, seen=(SEEN_WALL, SEEN_TOKEN), rejected=(REJECTED,))
    view = MatchView(make_log(seconds=3, sees=[rec]))
    page = Page(export_html(view.log, "m.mcap"))
    arrays, (see,) = page.arrays(), page.data()["sees"]
    assert see["t"] == 2 * SEC and see["zone"] == 1
    # The frustum (8 segments), a line to each of the 2 markers returned, an X (2) on the rejected one.
    assert see["segments"] == [0, 12]
    segs, cols = G.beam_segments([rec])
    np.testing.assert_array_equal(arrays["beam_segments"], segs)
    assert arrays["beam_colours"][8].tolist() == [51, 255, 89]  # a seen line: SEEN_COLOUR
    assert see["labels"] == [["\u2717 45 side: occluded by token 32", 1.0, -0.945, 0.105]]
    assert see["codes"] == [3] and see["bodies"] == [2]
    assert see["fov"] == pytest.approx(2 * math.atan(240 / 463))


def test_the_page_holds_consoles_robot_states_scores_and_events():
    view = MatchView(make_log(seconds=5))
    data = page_data(view, "m.mcap")[0]
    console0 = data["consoles"]["0"]
    assert console0[0] == [0, "status", "program started: bot0.py", ""]
    assert console0[1] == [20_000, "stdout", "hello", "bot0.py:3"]
    assert [row[1] for row in console0[-3:]] == ["traceback", "traceback", "error"]
    robot0 = data["robots"][0]
    assert [(c["t"], c["status"]) for c in robot0["changes"]] == [(0, "running"), (3 * SEC, "crashed")]
    assert robot0["changes"][1]["detail"] == "ZeroDivisionError at bot0.py:9: division by zero"
    assert robot0["changes"][1]["traceback"].endswith("ZeroDivisionError: division by zero")
    # Team 2 gets 1 point at 0.5 s, team 0 five at 1 s.
    k = data["scores"]["times"].index(SEC)
    assert data["scores"]["values"][k] == [5, 0, 1, 0]
    assert data["scores"]["values"][data["scores"]["times"].index(SEC // 2)] == [0, 0, 1, 0]
    marks = {(t, zone, kind) for t, zone, kind, _ in data["marks"]}
    assert (2 * SEC, 1, "print") in marks and (3 * SEC, 0, "error") in marks and (SEC, 0, "score") in marks
    assert [m[3] for m in data["marks"] if m[:3] == [2 * SEC, 1, "print"]] == \
        ["robot 1 printed: robot one here (bot1.py:4)"]
    assert data["speeds"][0] == 0.1 and data["speeds"][-1] == 16


def test_header_has_the_facts_and_the_final_result_its_breakdown():
    text = export_html(make_log(seconds=5), "m.mcap")
    header = text[text.index("<header"):text.index("</header>")]
    assert "<h1>m.mcap</h1>" in header and "180 s match" in header and "seed 0" in header
    assert "robot 0 \u00b7 bot0.py" in header and "robot 1 \u00b7 bot1.py" in header
    final = text[text.index("<details id=\"final\" open>"):text.index("</details>")]  # open: in sight
    assert "token 32 (ore)" in final and "+5" in final and "status: complete" in final


def test_the_page_holds_the_story_strip_bars_score_causes_plot_range_and_banner(tmp_path):
    """The story as the live viewer tells it: the strip's bars (panels.strip_bars, checked by hand
    in test_viewer), each score change with why, the plot's range and the end banner."""
    text = export_html(make_log(seconds=5), "m.mcap")
    story = Page(text).data()["story"]
    strip = story["strip"]
    assert (strip["lo"], strip["hi"], strip["height"]) == (0, 5 * SEC, 46)
    assert strip["rows"] == ["print", "see()", "error", "score"]
    # 500 bins over 5 s, 2 units of the 1000 across each: robot 0's prints at 20 us and 1 s and
    # robot 1's at 2 s (row 0, a lane of 2.5 each), the crash's error at 3 s (row 2), team 0's
    # score change at 1 s and team 2's at 0.5 s (row 3).
    yellow, green, red = (P.css_rgb(G.team_colour(z)) for z in (0, 1, 2))
    assert [(row, x, y, w, h, colour, t) for row, x, y, w, h, colour, t, _ in strip["bars"]["all"]] == [
        (0, 0.0, 0.0, 12.0, 2.5, yellow, 20_000), (0, 200.0, 0.0, 12.0, 2.5, yellow, SEC),
        (0, 400.0, 2.5, 12.0, 2.5, green, 2 * SEC), (2, 600.0, 24.0, 12.0, 2.5, yellow, 3 * SEC),
        (3, 200.0, 36.0, 12.0, 2.5, yellow, SEC), (3, 100.0, 41.0, 12.0, 2.5, red, SEC // 2)]
    assert strip["bars"]["all"][-1][7] == ("0.500 s: team 2 red +1 (0 \u2192 1): robot 2 has been entirely "
                                           "outside its zone (the left-zone point)")
    # One robot's bars fill its rows: robot 1 printed once, at 2 s, and scored nothing.
    assert [(row, y, h, t) for row, _, y, _, h, _, t, _ in strip["bars"]["1"]] == [(0, 0.0, 10.0, 2 * SEC)]
    assert [t for *_, t, _ in strip["bars"]["0"]] == [20_000, SEC, 3 * SEC, SEC]
    assert sorted(strip["bars"]) == ["0", "1", "all"]
    assert story["score_events"] == [
        [SEC // 2, 2, "team 2 red +1 (0 \u2192 1): robot 2 has been entirely outside its zone (the left-zone point)"],
        [SEC, 0, "team 0 yellow +5 (0 \u2192 5): token 32 (ore) now in zone 0, now controlled by robot 0"]]
    assert story["plot"]["y_range"] == [-1.0, 6.0] and story["recent"] == 4  # scores 0..5, a point of room
    banner = text[text.index("<div id=\"banner\" hidden>"):]
    banner = banner[:banner.index("</div></div></div>")]
    assert "Match over: 0 yellow wins with 5" in banner
    assert "0 yellow 5 \u00b7 1 green 0 \u00b7 2 red 1 \u00b7 3 blue 0" in banner
    # A file without a result (cut off after 4 s) says where it ends instead.
    text = export_file(write_match(tmp_path / "m.mcap", seconds=10, finish=False, until=4), tmp_path / "m.html").read_text()
    assert "<b>The file ends at 4.00 s</b>: it holds no final result." in text


# -- matches that end early ----------------------------------------------------------------------

def test_a_cut_off_file_exports_with_a_notice_of_where_it_ends(tmp_path):
    partial = write_match(tmp_path / "m.mcap", seconds=10, finish=False, until=4)
    out = export_file(partial, tmp_path / "m.html")
    text = out.read_text()
    data = Page(text).data()
    assert data["complete"] is False and data["recorded_until"] == 4.0 and data["end"] == 4 * SEC
    assert "This match file is cut off: it shows the match up to 4 s (of 10 s), its last complete second." in text
    assert "recorded until 4.00 s" in text


def test_an_aborted_match_exports_with_where_and_why_it_was_aborted(tmp_path):
    w = MatchWriter(tmp_path / "a.mcap")
    w.inputs({"version": "test", "seed": 3, "config": {"duration": 10.0}, "files": {}})
    w.scene(scene())
    for step in range(2 * 64 + 1):
        w.poses(step * STEP, step, robot_poses(step * STEP))
        if step and step % 64 == 0:
            w.state_hash(step * STEP, step // 64, "0" * 64)
    abort = {"message": "robot 0 took over 10 s of real time in one call", "file": "bot0.py", "line": 7}
    w.result(2 * SEC, Result.from_json({"status": "aborted", "recorded_until": 2.0, "breakdown": [], "robots": [],
                                        "scores": {"0": 0, "1": 0, "2": 0, "3": 0}, "abort": abort}))
    w.finish()
    text = export_file(tmp_path / "a.mcap").read_text()
    assert ("The recording was aborted at 2 s: robot 0 took over 10 s of real time in one call (bot0.py:7)"
            in text)
    assert "aborted \u2014 recorded until 2.00 s" in text and "seed 3" in text
    assert Page(text).data()["complete"] is False


def test_a_flood_of_prints_keeps_its_first_and_last_lines_and_says_what_is_left_out():
    log = make_log(seconds=5)
    flood = [LogLine(1_000 * k, 1, "stdout", f"line {k}", "bot1.py", 5) for k in range(MAX_PRINTED_LINES + 29)]
    log.logs = sorted(log.logs + flood, key=lambda line: line.t_ns)
    thinned, (gap,) = thin_logs(log)
    assert gap == Gap(1, 30, 1_000 * (MAX_PRINTED_LINES // 2), 1_000 * (MAX_PRINTED_LINES // 2 + 29))
    kept = [line.text for line in thinned.logs if line.zone == 1]
    half = MAX_PRINTED_LINES // 2
    assert kept[:half] == [f"line {k}" for k in range(half)]
    assert kept[half:-1] == [f"line {k}" for k in range(half + 30, MAX_PRINTED_LINES + 29)]
    assert kept[-1] == "robot one here"  # robot 1's own line at 2 s
    assert [line for line in thinned.logs if line.zone == 0] == [line for line in log.logs if line.zone == 0]
    text = export_html(log, "m.mcap")
    notice = (f"Robot 1 printed {MAX_PRINTED_LINES + 30:,} lines: this page leaves out 30 of them, printed from "
              f"{half * 1_000 / SEC:.3f} s to {(half + 29) * 1_000 / SEC:.3f} s")
    assert notice in text
    console = Page(text).data()["consoles"]["1"]
    at = next(k for k, line in enumerate(console) if line[1] == "status" and "leaves out" in line[2])
    assert console[at][0] == half * 1_000 and console[at - 1][2] == f"line {half - 1}"
    assert console[at + 1][2] == f"line {half + 30}"
    marks = [m for m in Page(text).data()["marks"] if m[1] == 1 and m[2] == "print"]
    assert len(marks) == MAX_PRINTED_LINES  # one for each line kept


def test_tracebacks_are_never_left_out():
    log = make_log(seconds=5)
    log.logs = [LogLine(k, 0, "traceback" if k % 2 else "stdout", f"t{k}", "bot0.py", 1) for k in range(40)]
    thinned, (gap,) = thin_logs(log, limit=10)
    assert [line.text for line in thinned.logs if line.stream == "traceback"] == [f"t{k}" for k in range(1, 40, 2)]
    assert gap.count == 10 and [line.text for line in thinned.logs if line.stream == "stdout"] == \
        ["t0", "t2", "t4", "t6", "t8", "t30", "t32", "t34", "t36", "t38"]


# -- one file, nothing fetched, text stays text, same bytes ----------------------------------------

def test_the_demo_page_is_one_small_file_that_fetches_nothing(demo_mcap, tmp_path):
    text = export_file(demo_mcap, tmp_path / "demo.html").read_text()
    assert len(text.encode()) < 10_000_000
    page = Page(text)
    # Every script and style is inline: no element names anything to load.
    for tag, attrs in page.elements:
        assert not {"src", "href", "srcset", "data", "poster"} & set(attrs), (tag, attrs)
        assert tag not in ("link", "iframe", "object", "embed", "img", "base"), tag
    assert [a.get("type") for a, _ in page.scripts] == ["application/octet-stream", "application/octet-stream", None]
    for needle in ("http://", "https://", "@import", "url(", "import(", "fetch(", "XMLHttpRequest", "WebSocket"):
        assert needle not in text, needle
    data = page.data()
    assert data["end"] == 180 * SEC and len(data["sees"]) > 100 and data["complete"] is True


def test_two_exports_of_one_file_are_byte_identical(demo_mcap, tmp_path):
    a = export_file(demo_mcap, tmp_path / "a.html").read_bytes()
    b = export_file(demo_mcap, tmp_path / "b.html").read_bytes()
    assert a == b


def test_untrusted_text_in_the_match_stays_text(tmp_path):
    evil = "</script><script>alert(1)</script><!--"
    log = make_log(seconds=2)
    log.logs[0] = replace(log.logs[0], text=evil)
    robots = log.scene.robots
    log.scene = replace(log.scene, robots=(replace(robots[0], program="<img src=x onerror=alert(1)>.py"),
                                           *robots[1:]))
    text = export_html(log, "<b>m</b>.mcap")
    page = Page(text)
    assert len(page.scripts) == 3
    assert not any(tag == "img" or "onerror" in attrs for tag, attrs in page.elements)
    assert "<h1>&lt;b&gt;m&lt;/b&gt;.mcap</h1>" in text and "&lt;img src=x onerror=alert(1)&gt;.py" in text
    assert page.data()["consoles"]["0"][1][2] == evil
    assert page.data()["robots"][0]["program"] == "<img src=x onerror=alert(1)>.py"


def test_the_export_reads_formats_only(demo_mcap, tmp_path):
    """The export, like the viewer, never imports the engine (nor viser: it serves nothing)."""
    code = ("import sys; from robocon.viewer.export import export_file; "
            f"export_file({str(demo_mcap)!r}, {str(tmp_path / 'x.html')!r}); "
            "bad = sorted(m for m in sys.modules if m.startswith(('robocon.engine', 'viser', 'greenlet', 'pymunk')));"
            "print(bad)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


# -- the command line ----------------------------------------------------------------------------

def test_cli_export_writes_beside_the_file_or_to_o(tmp_path, monkeypatch):
    write_match(tmp_path / "m.mcap", seconds=2)
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    done = runner.invoke(cli, ["export", "m.mcap"])
    assert done.exit_code == 0, done.output
    assert default_output("m.mcap") == Path("m.html") and (tmp_path / "m.html").exists()
    assert done.output.startswith("m.html: ")
    done = runner.invoke(cli, ["export", "m.mcap", "-o", "other.html"])
    assert done.exit_code == 0 and (tmp_path / "other.html").read_bytes() == (tmp_path / "m.html").read_bytes()


def test_a_page_of_two_matches_holds_b_where_they_part_and_what_differs(tmp_path, monkeypatch):
    """test_viewer's match a and its match b (robot 0 faster after 1.5 s, robot 1 printing
    "robot one there" at 2 s): b's poses and boxes, consoles and scores, the divergence at robot 0's
    first differing step (97, 1.515625 s) and, every 16 steps, what differs."""
    a, b = write_match(tmp_path / "a.mcap", seconds=5), write_match(tmp_path / "b.mcap", seconds=5, variant=True)
    monkeypatch.chdir(tmp_path)
    done = CliRunner().invoke(cli, ["export", "a.mcap", "b.mcap"])
    assert done.exit_code == 0, done.output
    assert default_output("a.mcap", "b.mcap") == Path("a-vs-b.html") and done.output.startswith("a-vs-b.html: ")
    text = (tmp_path / "a-vs-b.html").read_text()
    page = Page(text)
    other, arrays = page.data()["other"], page.arrays()
    view_b = MatchView(read_match(b))
    np.testing.assert_array_equal(arrays["b_poses"].transpose(2, 0, 1), view_b.poses)
    np.testing.assert_array_equal(arrays["b_inst_body"], G.build_instances(view_b.scene).body)
    # Robot 0 at 4 s: x = -2 + 1.6 = -0.4 in a, -2 + 0.6 + 0.5 * 2.5 = -0.15 in b.
    k = [round(t) for t in arrays["b_times"]].index(4 * SEC)
    assert arrays["b_poses"][0, :, k].tolist() == pytest.approx([-0.15, 0.0, 0.0], abs=1e-6)
    assert other["title"] == "b.mcap" and other["divergence"] == 97 * STEP
    assert other["divergence_title"].startswith("1.516 s: a and b part: ")
    assert [line[2] for line in other["consoles"]["1"] if line[1] == "stdout"] == ["robot one there"]
    assert other["scores"]["values"][-1] == [5, 0, 1, 0]
    at = other["at"]
    assert at["times"] == list(range(0, 5 * SEC + 1, 16 * STEP))  # every 16 steps of a: 0.25 s
    assert at["lines"][16] == ["robot 0 is 0.25 m apart", "the scores are the same"]  # 4 s
    assert at["lines"][0] == ["every body is in the same place in both", "the scores are the same"]
    differences = text[text.index("<section id='differences'>"):]
    differences = differences[:differences.index("</section>")]
    assert "<button id='jump-divergence'>Jump to divergence</button>" in differences
    assert "First divergence at <span data-seek='1.515625'" in differences
    assert "<b>In the end</b>: a: 0 yellow wins with 5; b: 0 yellow wins with 5" in differences
    assert "b: 0 yellow wins with 5 (0 yellow 5 \u00b7 1 green 0 \u00b7 2 red 1 \u00b7 3 blue 0)" in text  # the banner
    # A page of one match has none of it.
    one = export_html(read_match(a), "a.mcap")
    assert Page(one).data()["other"] is None and "id='differences'" not in one and "b_poses" not in Page(one).data()["arrays"]
    # Bad input: the second file is named in the error, as for the first.
    (tmp_path / "bad.mcap").write_bytes(b"not a match file at all")
    done = CliRunner().invoke(cli, ["export", "a.mcap", "bad.mcap"])
    assert done.exit_code == 2 and "bad.mcap" in done.output and "Traceback" not in done.output


def run_cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "robocon", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("content", [b"\x89MCAP0\r\n garbage", b"not a match file at all", None])
def test_cli_bad_files_get_the_same_one_line_error_as_replay(tmp_path, content):
    if content is None:  # a real match file cut before its first whole second
        write_match(tmp_path / "full.mcap", seconds=3)
        content = (tmp_path / "full.mcap").read_bytes()[:300]
    (tmp_path / "bad.mcap").write_bytes(content)
    export = run_cli("export", "bad.mcap", cwd=tmp_path)
    replay = run_cli("replay", "bad.mcap", "--port", "0", cwd=tmp_path)
    assert export.returncode == replay.returncode == 2
    assert len(export.stderr.strip().splitlines()) == 1 and export.stderr.startswith("robocon: error: bad.mcap: ")
    assert export.stderr == replay.stderr
    assert not (tmp_path / "bad.html").exists()


def test_cli_refuses_outputs_it_cannot_write(tmp_path):
    write_match(tmp_path / "m.mcap", seconds=1)
    missing = run_cli("export", "m.mcap", "-o", "nowhere/m.html", cwd=tmp_path)
    assert missing.returncode == 2
    assert missing.stderr == "robocon: error: nowhere/m.html: cannot write the page: no such folder 'nowhere'\n"
    itself = run_cli("export", "m.mcap", "-o", "m.mcap", cwd=tmp_path)
    assert itself.returncode == 2 and "is the match file itself" in itself.stderr
    assert (tmp_path / "m.mcap").read_bytes()[:8] == b"\x89MCAP0\r\n"
    absent = run_cli("export", "absent.mcap", cwd=tmp_path)
    assert absent.returncode == 2
    assert absent.stderr == "robocon: error: absent.mcap: cannot read: No such file or directory\n"
