"""Files from strangers are safe to open (issue 15): nothing in a match file reaches the mentor's
terminal as a command, reorders what the viewer shows, or is readable by another web page.
The hostile files are made at test time by tests/hostile.py."""

from __future__ import annotations

import base64
import json
import math
import os
import re
import subprocess
import sys
import threading
import tracemalloc
import zlib

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hostile
from robocon.cli import cli
from robocon.formats import schema as S
from robocon.formats.reader import Budget, MatchFileError, read_match, read_match_bytes
from robocon.formats.text import bidi_safe, html_text, terminal_safe
from robocon.formats.units import NS


# -- terminal ------------------------------------------------------------------------------------


def test_terminal_safe_by_hand():
    assert terminal_safe("a\tb") == "a\tb"
    assert terminal_safe("\x1b]0;t\x07") == "\\x1b]0;t\\x07"
    assert terminal_safe("x\ny\rz\x00\x7f\x9b") == "x\\x0ay\\x0dz\\x00\\x7f\\x9b"
    assert terminal_safe("evil\u202egnp.py") == "evil\\u202egnp.py"
    assert terminal_safe("\u2066a\u2069\u200f") == "\\u2066a\\u2069\\u200f"
    assert terminal_safe("caf\u00e9 \u2713 \U0001f600") == "caf\u00e9 \u2713 \U0001f600"  # text stays text
    assert terminal_safe("\udcff") == "\\udcff"  # undecodable output cannot be written as UTF-8
    assert bidi_safe("\x1b evil\u202e") == "\x1b evil\\u202e"
    assert html_text("<b>\u202e</b>") == "&lt;b&gt;\\u202e&lt;/b&gt;"


def assert_no_raw(text: str):
    for raw in hostile.RAW:
        assert raw not in text, (raw, text)


def test_info_escapes_every_text_from_the_file(tmp_path):
    path = tmp_path / "escapes.mcap"
    hostile.escapes_file(path)
    result = CliRunner().invoke(cli, ["info", str(path)])
    assert result.exit_code == 0, result.output
    out = result.output
    assert_no_raw(out)
    shown = terminal_safe(hostile.NASTY)
    assert "\t" in shown and shown in out
    assert f"aborted: {shown}" in out          # the abort message
    assert f"{shown}.py" in out                # the program name
    assert f"({shown})" in out                 # a breakdown reason
    # --json escapes by JSON's own rules (every control and non-ASCII character as \uNNNN)
    result = CliRunner().invoke(cli, ["info", "--json", str(path)])
    assert result.exit_code == 0 and result.output.isascii() and "\x1b" not in result.output
    assert json.loads(result.output)["robots"][0]["program"] == hostile.NASTY + ".py"


def test_diff_escapes_every_text_from_the_files(tmp_path):
    # Two files whose every text differs, one of them all escapes: what diff prints of them (the
    # differing inputs, printed lines and the file:line that printed them) is escaped.
    nasty, plain = tmp_path / "escapes.mcap", tmp_path / "plain.mcap"
    hostile.escapes_file(nasty)
    plain.write_bytes(hostile.recording())
    result = CliRunner().invoke(cli, ["diff", str(nasty), str(plain)])
    assert result.exit_code == 1, result.output
    assert_no_raw(result.output)
    assert "robot 0's output differs" in result.output
    assert f"({terminal_safe(hostile.NASTY)}.py:" in result.output  # the file that printed the line


def test_record_escapes_what_programs_print(tmp_path):
    (tmp_path / "bot.py").write_text(f"import robot\nR = robot.Robot()\nprint({hostile.NASTY!r})\n"
                                     f"raise ValueError({hostile.CLEAR!r})\n")
    done = subprocess.run([sys.executable, "-m", "robocon", "record", "bot.py", "--duration", "1"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert_no_raw(done.stdout + done.stderr)
    assert terminal_safe(hostile.NASTY) in done.stdout
    assert "ValueError: \\x1b[2J" in done.stdout  # the traceback's last line


def test_verify_escapes_what_differs(tmp_path):
    # A printed line changed to one with escapes: verify says DIFFERENT and shows it escaped.
    msgs = hostile.decoded(hostile.recording())
    k = next(i for i, (topic, _, _) in enumerate(msgs) if topic == "/log")
    topic, t, obj = msgs[k]
    msgs[k] = (topic, t, {**obj, "message": hostile.NASTY})
    path = tmp_path / "changed.mcap"
    hostile.rewrite(path, msgs)
    done = subprocess.run([sys.executable, "-m", "robocon", "verify", str(path), "--yes"], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "DIFFERENT" in done.stdout
    assert_no_raw(done.stdout + done.stderr)


# -- the viewer ----------------------------------------------------------------------------------


def test_viewer_neutralises_bidi_overrides(tmp_path):
    from robocon.viewer import panels as P
    from robocon.viewer.export import export_html
    from robocon.viewer.model import MatchView

    path = tmp_path / "escapes.mcap"
    hostile.escapes_file(path)
    log = read_match(path)
    view = MatchView(log)
    assert hostile.RLO in view.console_lines(0)[1].text  # the model keeps the file's exact text
    notices = "".join(P.notice_html(n) for n in view.notices())  # the abort message
    assert hostile.RLO not in notices and "\\u202e" in notices
    page = export_html(log, "escapes.mcap")
    data = re.search(r'id="robocon-data">([^<]*)<', page).group(1)
    texts = json.loads(zlib.decompress(base64.b64decode(data)))
    shown = json.dumps(texts, ensure_ascii=False)
    assert hostile.RLO not in shown and hostile.RLO not in page
    assert "\\\\u202e" in shown  # shown as the six characters \u202e


@pytest.fixture
def app_server():
    import contextlib
    import io

    import viser

    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()


def test_live_viewer_console_neutralises_bidi_overrides(tmp_path, app_server):
    from robocon.viewer.app import ViewerApp
    from robocon.viewer.model import MatchView

    path = tmp_path / "escapes.mcap"
    hostile.escapes_file(path)
    app = ViewerApp(app_server, "escapes.mcap", MatchView(read_match(path)))
    try:
        app.seek(app.view.end_ns)
        html = app.console_html[0].content
        assert "\\u202e" in html and hostile.RLO not in html
        assert all(hostile.RLO not in option for option in app.robot_dropdown.options)
    finally:
        app.close()


# -- the viewer's WebSocket: same origin only ----------------------------------------------------


def test_origin_rule_by_hand():
    from robocon.viewer.server import origin_allowed

    assert origin_allowed(None, "127.0.0.1:8080", "127.0.0.1")  # not a browser
    assert origin_allowed("http://127.0.0.1:8080", "127.0.0.1:8080", "127.0.0.1")
    assert origin_allowed("http://localhost:8080", "localhost:8080", "127.0.0.1")
    assert not origin_allowed("https://evil.example", "127.0.0.1:8080", "127.0.0.1")
    assert not origin_allowed("http://127.0.0.1:9999", "127.0.0.1:8080", "127.0.0.1")  # another local page
    assert not origin_allowed("null", "127.0.0.1:8080", "127.0.0.1")  # a file:// page or a sandbox
    # DNS re-binding: evil.example made to resolve to 127.0.0.1; Origin and Host agree, the name is foreign.
    assert not origin_allowed("http://evil.example:8080", "evil.example:8080", "127.0.0.1")
    # Listening on every address (--host 0.0.0.0), the page is reached by the machine's name.
    assert origin_allowed("http://lab-pc:8080", "lab-pc:8080", "0.0.0.0")
    assert not origin_allowed("http://evil.example", "lab-pc:8080", "0.0.0.0")


def test_viewer_refuses_a_foreign_origin(tmp_path):
    import viser
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    from robocon.viewer.server import serve

    path = tmp_path / "m.mcap"
    path.write_bytes(hostile.recording())
    urls, stop = [], threading.Event()
    thread = threading.Thread(target=serve, args=(path, "127.0.0.1", 0), kwargs={"ready": urls.append, "stop": stop})
    thread.start()
    try:
        for _ in range(600):
            if urls:
                break
            thread.join(0.1)
        url = urls[0].replace("http://", "ws://")
        protocol = [f"viser-v{viser.__version__}"]

        def first_message(origin):
            with connect(url, origin=origin, subprotocols=protocol, open_timeout=30) as ws:
                try:
                    return ws.recv(timeout=30), None
                except ConnectionClosed as closed:
                    return None, closed

        got, closed = first_message(urls[0])  # the viewer's own page
        assert got is not None and closed is None
        got, closed = first_message("https://evil.example")
        assert got is None and closed.rcvd.code == 1008  # closed before anything was sent
    finally:
        stop.set()
        thread.join(30)


# -- budgets and validated values (item 2) --------------------------------------------------------

LIMIT = 500_000_000  # bytes any command may take on a hostile file (issue 15)

# Values that are of the right JSON type, or nearly, but out of every range a record keeps to.
hostile_numbers = st.sampled_from([2**64 - 1, 2**63, -2**63 - 1, 2**70, -1, -5, 4, 99, 0, 1e308, -1e308,
                                   math.inf, -math.inf, math.nan, 1e-320, 0.5, 3600.5, 10**30])
hostile_texts = st.sampled_from(["", "robot99", "robot-1", "robot", hostile.NASTY, "\x00", "x" * 100_000,
                                 "../../etc/passwd", "1e999", "NaN", "\ud800"])
hostile_leaves = hostile_numbers | hostile_texts | st.sampled_from([None, True, False, [], {}, [0] * 5000])


def mutate_value(draw, value, depth=0):
    """`value` with one leaf (a number, a text, a boolean, null) somewhere in it replaced by a
    hostile value; containers keep their shape, so the record reaches the checks on values."""
    if isinstance(value, dict) and value:
        key = draw(st.sampled_from(sorted(value)))
        return {**value, key: mutate_value(draw, value[key], depth + 1)}
    if isinstance(value, list) and value:
        i = draw(st.integers(0, len(value) - 1))
        out = list(value)
        out[i] = mutate_value(draw, value[i], depth + 1)
        return out
    return draw(hostile_leaves)


def _topics():
    return sorted({topic for topic, _, _ in hostile.decoded(hostile.recording())})


def check_within(fn):
    """fn() under tracemalloc: its peak allocation stays under LIMIT."""
    tracemalloc.start()
    try:
        return fn()
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak < LIMIT, peak


def exercise_viewer(data: bytes) -> None:
    """What the viewer does with a file: its model, every query over the match, the geometry of
    every see(), the exported page. Refusing the file (MatchFileError) is fine."""
    from robocon.viewer import geometry as G
    from robocon.viewer import panels as P
    from robocon.viewer.export import export_html
    from robocon.viewer.model import MatchView

    try:
        log = read_match_bytes(data, "hostile.mcap")
    except MatchFileError as exc:
        assert "\n" not in str(exc)
        return
    view = MatchView(log)
    for t in (view.start_ns, (view.start_ns + view.end_ns) // 2, view.end_ns, view.end_ns + NS):
        view.frame_at(t), view.score_at(t), view.seen_recently(t), view.score_events_upto(t)
        for zone in view.zones:
            view.console(zone, t), view.robot_state(zone, t), view.latest_see(zone, t)
        view.next_mark(t), view.prev_mark(t), view.marks_at(t)
    view.marks(), view.notices(), view.final_lines(), P.final_html(view)
    scores = view.score_at(view.end_ns)
    P.score_html(view, scores), P.score_html(view, scores, scores), P.banner_html(view, view)
    P.recent_html(view.score_events_upto(view.end_ns)), P.strip_html(view, view.start_ns, view.end_ns)
    for zone in view.zones:
        view.robot_changes(zone)
    G.rejected_labels(view.sees, view.bodies)
    export_html(log, "hostile.mcap")


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data())
def test_mutated_values_give_exit_0_or_2_and_never_a_traceback(data, tmp_path_factory):
    msgs = hostile.decoded(hostile.recording())
    topic = data.draw(st.sampled_from(_topics()), label="topic")
    k = data.draw(st.sampled_from([i for i, m in enumerate(msgs) if m[0] == topic]), label="message")
    _, t, obj = msgs[k]
    how = data.draw(st.sampled_from(["value", "time"] if topic != S.POSES else ["pose", "time"]), label="how")
    if how == "value":
        obj = mutate_value(data.draw, obj)
    elif how == "pose":
        step, _, count = S.decode_pose_header(obj)
        recs = np.frombuffer(obj[S.POSE_HEADER.size:], S.POSE_RECORD).copy()
        if count:
            j = data.draw(st.integers(0, count - 1))
            recs[j]["i"] = data.draw(st.sampled_from([0, count, 255, 65535]))
            recs[j]["p"][data.draw(st.integers(0, 2))] = data.draw(st.sampled_from([np.nan, np.inf, -1e38, 1e6]))
        obj = S.encode_poses(data.draw(st.sampled_from([step, 2**32 - 1, 0])), False, recs)
    else:
        t = data.draw(st.sampled_from([2**64 - 1, 2**63, 2**63 - 1, 0, t + 1, 3600 * NS + 1]), label="log_time")
    msgs[k] = (topic, t, obj)
    path = tmp_path_factory.mktemp("values") / "hostile.mcap"
    raw = hostile.write_any(path, msgs)
    for args in (["info", str(path)], ["info", "--json", str(path)]):
        result = check_within(lambda: CliRunner().invoke(cli, args))
        assert result.exit_code in (0, 2), result.output
        assert result.exception is None or isinstance(result.exception, SystemExit), repr(result.exception)
        assert_no_raw(result.output)
        if result.exit_code == 2:
            assert len(result.output.strip().splitlines()) == 1
    check_within(lambda: exercise_viewer(raw))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_mutated_values_through_verify(data, tmp_path_factory):
    # verify re-simulates: DIFFERENT (1) is an honest verdict on a changed file; a traceback is not.
    msgs = hostile.decoded(hostile.recording())
    topic = data.draw(st.sampled_from([t for t in _topics() if t != S.POSES]), label="topic")
    k = data.draw(st.sampled_from([i for i, m in enumerate(msgs) if m[0] == topic]), label="message")
    msgs[k] = (topic, msgs[k][1], mutate_value(data.draw, msgs[k][2]))
    path = tmp_path_factory.mktemp("verify") / "hostile.mcap"
    hostile.write_any(path, msgs)
    done = subprocess.run([sys.executable, "-m", "robocon", "verify", str(path), "--yes"], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode in (0, 1, 2), done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    assert_no_raw(done.stdout + done.stderr)


def test_budget_by_hand():
    from robocon.engine import scheduler
    from robocon.formats.units import PRINT_BYTE_CAP, PRINT_LINE_CAP, PRINT_LINE_CHARS

    # The reader budgets by the engine's own print caps.
    assert (scheduler.LINE_CAP, scheduler.BYTE_CAP, scheduler.MAX_LINE) == (PRINT_LINE_CAP, PRINT_BYTE_CAP,
                                                                         PRINT_LINE_CHARS)
    # A 180 s match of 4 robots: 64 steps a second (+ one second), 1,010,000 lines per robot x 2.
    b = Budget.of(180, 4)
    assert b.poses == 180 * 64 + 64 + 1
    assert b.lines == 2 * 4 * 1_010_000
    assert b.events == 4 * 4 * (180 * 1000 + 10_000)
    # bytes: 4 x (4 robots x (50 MB x 6 + 1,010,000 x 200) + 180 x 512 KiB + 64 MiB)
    assert b.bytes == 4 * (4 * (50_000_000 * 6 + 1_010_000 * 200) + 180 * 512 * 1024 + (64 << 20))
    assert Budget.of(10, 1).lines < Budget.of(180, 4).lines and Budget.of(10, 1).bytes < b.bytes


def _with_extra(topic, payload, n, duration=2):
    """The real recording plus n copies of one message (before its result)."""
    msgs = hostile.decoded(hostile.recording(duration))
    result = next(i for i, m in enumerate(msgs) if m[0] == S.RESULT)
    t = msgs[result][1]
    return msgs[:result] + [(topic, t, payload)] * n + msgs[result:]


def test_many_empty_records_are_over_budget(tmp_path):
    # 10 million empty /tf messages in a small file (2.85 GB before): a 2 s, 1 robot match holds
    # a few thousand records; the file is refused on one line before they are decoded.
    path = tmp_path / "tf.mcap"
    hostile.write_any(path, _with_extra(S.FOX_TF, b"{}", 300_000))
    result = check_within(lambda: CliRunner().invoke(cli, ["info", str(path)]))
    assert result.exit_code == 2 and len(result.output.strip().splitlines()) == 1
    assert "over budget" in result.output and "records" in result.output


def test_one_huge_printed_line_is_over_budget(tmp_path):
    # A printed line of 64 MB (a real one is cut at 10,000 characters): refused before it is
    # decoded, in a file of a few hundred kB.
    msgs = hostile.decoded(hostile.recording())
    k = next(i for i, m in enumerate(msgs) if m[0] == S.FOX_LOG)
    topic, t, obj = msgs[k]
    msgs[k] = (topic, t, {**obj, "message": "A" * (64 << 20)})
    path = tmp_path / "line.mcap"
    raw = hostile.write_any(path, msgs)
    assert len(raw) < 2_000_000
    result = check_within(lambda: CliRunner().invoke(cli, ["info", str(path)]))
    assert result.exit_code == 2 and "over budget" in result.output, result.output


def test_more_robots_than_the_arena_has_zones(tmp_path):
    # A file claiming thousands of robots made replay quadratic; no arena has more than 4 zones.
    msgs = hostile.decoded(hostile.recording())
    for k, (topic, t, obj) in enumerate(msgs):
        if topic == S.INPUTS:
            config = obj["config"]
            msgs[k] = (topic, t, {**obj, "config": {**config, "robots": config["robots"] * 1000}})
    path = tmp_path / "robots.mcap"
    hostile.write_any(path, msgs)
    result = CliRunner().invoke(cli, ["info", str(path)])
    assert result.exit_code == 2 and "1000 robots; an arena has 4 zones" in result.output, result.output



# -- verify in a box (item 1) -----------------------------------------------------------------------

from robocon import consent  # noqa: E402
from robocon.engine import confine  # noqa: E402


def robocon(args, cwd, **kwargs):
    return subprocess.run([sys.executable, "-m", "robocon", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300, **kwargs)


def test_verify_asks_before_running_a_strangers_programs(tmp_path):
    # A file made elsewhere (here: not by `robocon record` on this computer): with no terminal to
    # ask on, verify runs nothing and says how to allow it; with --yes it runs and compares.
    path = tmp_path / "stranger.mcap"
    path.write_bytes(hostile.recording())
    done = robocon(["verify", str(path)], tmp_path, stdin=subprocess.DEVNULL)
    assert done.returncode == 2 and done.stdout == ""
    (line,) = done.stderr.strip().splitlines()
    assert "not recorded on this computer" in line and "--yes" in line and "nothing was run" in line
    done = robocon(["verify", str(path), "--yes"], tmp_path, stdin=subprocess.DEVNULL)
    assert done.returncode == 0 and "identical" in done.stdout, done.stdout + done.stderr
    # A file you recorded yourself is verified without a question.
    (tmp_path / "bot.py").write_text("import robot\nR = robot.Robot()\nprint('mine')\n")
    assert robocon(["record", "bot.py", "--duration", "1", "-q", "-o", "mine.mcap"], tmp_path).returncode == 0
    done = robocon(["verify", "mine.mcap"], tmp_path, stdin=subprocess.DEVNULL)
    assert done.returncode == 0 and "identical" in done.stdout, done.stderr


def test_the_question_says_what_will_run_and_no_means_no():
    text = consent.warning("m.mcap", ["bot.py", "helper.py"], confine.available())
    assert "runs the programs it holds (bot.py, helper.py) on this computer" in text
    assert "like any script from the person who sent it" in text
    asked = []
    with pytest.raises(consent.NoConsent, match="you did not agree"):
        consent.ask("m.mcap", ["bot.py"], [], yes=False, interactive=True,
                    confirm=lambda question: asked.append(question) or False)
    assert "cannot confine them" in asked[0] and asked[0].endswith("Run them?")
    consent.ask("m.mcap", ["bot.py"], [], yes=False, interactive=True, confirm=lambda question: True)
    consent.ask("m.mcap", ["bot.py"], [], yes=True, interactive=False, confirm=None)


@pytest.mark.skipif(not sys.platform.startswith("linux") or len(confine.available()) < 2,
                    reason="the box is Landlock and seccomp (Linux)")
def test_a_strangers_programs_cannot_write_outside_open_a_socket_or_change_the_verdict(tmp_path):
    outside, recorded = tmp_path / "outside.txt", tmp_path / "match.mcap"
    for name, text in hostile.attack_programs(outside, recorded).items():
        (tmp_path / name).write_text(text)
    # Recorded on "the sender's computer" (unconfined): every attack succeeds there (an older
    # match.mcap stands where the new one will be written).
    recorded.write_bytes(bytes(200))
    done = robocon(["record", "writer.py", "net.py", "tamper.py", "--duration", "1", "-q", "-o", "match.mcap"],
                   tmp_path, env={**os.environ, "ROBOCON_STATE_DIR": str(tmp_path / "sender")})
    assert done.returncode == 0, done.stderr
    assert [line.text for line in read_match(recorded).logs] == ["wrote outside", "socket opened",
                                                                  "wrote the match file"]
    outside.unlink()
    before = recorded.read_bytes()
    # Verified by the mentor: the same programs, confined, are refused each time, and nothing they
    # did changes the verdict: DIFFERENT, naming each refusal.
    done = robocon(["verify", "match.mcap", "--yes"], tmp_path, stdin=subprocess.DEVNULL)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "DIFFERENT" in done.stdout and "identical" not in done.stdout
    assert "re-simulated stdout 'refused PermissionError'" in done.stdout
    assert "re-simulated stdout 'socket refused'" in done.stdout
    assert "re-simulated stdout 'match file refused PermissionError'" in done.stdout
    assert not outside.exists() and recorded.read_bytes() == before


@pytest.mark.skipif(not sys.platform.startswith("linux") or len(confine.available()) < 2,
                    reason="the box is Landlock and seccomp (Linux)")
def test_a_strangers_programs_cannot_reach_an_abstract_socket(tmp_path):
    # A socket of an abstract name (no file, so Landlock does not cover it) that another program of
    # the mentor's listens on: recorded unconfined, the program reaches it (stream and datagram);
    # confined by verify, it reaches neither, and verify says DIFFERENT naming both refusals.
    import socket

    stream_name, datagram_name = f"robocon-test-stream-{os.getpid()}", f"robocon-test-datagram-{os.getpid()}"
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    inbox = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    with listener, inbox:
        listener.bind("\0" + stream_name)
        listener.listen(8)
        listener.setblocking(False)
        inbox.bind("\0" + datagram_name)
        inbox.setblocking(False)
        (tmp_path / "reach.py").write_text(hostile.abstract_socket_program(stream_name, datagram_name))
        done = robocon(["record", "reach.py", "--duration", "1", "-q", "-o", "match.mcap"], tmp_path,
                       env={**os.environ, "ROBOCON_STATE_DIR": str(tmp_path / "sender")})
        assert done.returncode == 0, done.stderr
        assert [line.text for line in read_match(tmp_path / "match.mcap").logs] == ["abstract connected",
                                                                                     "datagram sent"]
        listener.accept()[0].close()
        assert inbox.recv(100) == b"from a stranger"
        done = robocon(["verify", "match.mcap", "--yes"], tmp_path, stdin=subprocess.DEVNULL)
        assert done.returncode == 1, done.stdout + done.stderr
        assert "re-simulated stdout 'abstract refused'" in done.stdout
        with pytest.raises(BlockingIOError):  # nothing connected, nothing was sent
            listener.accept()
        with pytest.raises(BlockingIOError):
            inbox.recv(100)


def test_landlock_structures_and_rights_by_hand():
    # The kernel's structs (include/uapi/linux/landlock.h): the path rule is packed, 8 + 4 bytes;
    # the ruleset's attributes are three u64 (fs, net from ABI 4, scoped from ABI 6). ABI 1 knows
    # rights 0-12, ABI 2 adds REFER (13), ABI 3 TRUNCATE (14), ABI 5 IOCTL_DEV (15).
    import ctypes

    from robocon.engine import landlock

    assert ctypes.sizeof(landlock._PathBeneathAttr) == 12 and ctypes.sizeof(landlock._RulesetAttr) == 24
    assert [int(landlock.handled(abi)) for abi in (1, 2, 3, 4, 5, 6)] == [0x1fff, 0x3fff, 0x7fff, 0x7fff, 0xffff,
                                                                        0xffff]


_RULESET_CHILD = """
import json, os, socket, sys
from robocon.engine import landlock
box, outside, name = sys.argv[1:]
rules = landlock.Ruleset()
rules.allow(box)
rules.apply()
got = {"scoped": rules.scoped}
def attempt(what, do):
    try:
        do()
        got[what] = "allowed"
    except OSError as exc:
        got[what] = type(exc).__name__
attempt("write inside", lambda: open(os.path.join(box, "x"), "w").close())
attempt("read outside", lambda: open(outside).close())
attempt("list the root", lambda: os.listdir("/"))
attempt("abstract socket", lambda: socket.socket(socket.AF_UNIX).connect("\\0" + name))
print(json.dumps(got))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux") or confine._landlock() is None,
                    reason="Landlock is a Linux kernel's (5.13+)")
def test_landlock_ruleset_confines_a_process(tmp_path):
    # A process that allowed itself only its box: it writes there, reads nothing outside, and
    # (from ABI 6) reaches no abstract socket that a process outside listens on.
    import json
    import socket

    box, outside = tmp_path / "box", tmp_path / "outside.txt"
    box.mkdir()
    outside.write_text("the mentor's")
    name = f"robocon-test-landlock-{os.getpid()}"
    with socket.socket(socket.AF_UNIX) as listener:
        listener.bind("\0" + name)
        listener.listen(1)
        done = subprocess.run([sys.executable, "-c", _RULESET_CHILD, str(box), str(outside), name],
                              capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout)
    assert (box / "x").exists()
    assert got["write inside"] == "allowed"
    assert got["read outside"] == got["list the root"] == "PermissionError"
    assert got["abstract socket"] == ("PermissionError" if got["scoped"] else "allowed")
