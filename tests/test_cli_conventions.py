"""The command line's manners (issue 11, item 4), as a user meets them: colour (--color, NO_COLOR,
FORCE_COLOR), progress on a terminal and off one, `robocon new`, `replay --open`, a bad host,
`--version`, shell completion and one style for every error."""

from __future__ import annotations

import os
import pty
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

import robocon
from robocon import examples
from robocon.cli import cli
from robocon.console import colour_setting
from robocon.engine.match import runtime_versions
from robocon.formats.reader import read_match

HELLO = "import robot\nR = robot.Robot()\nprint('hello from', R.zone)\n"
TICKER = "import time\nimport robot\nR = robot.Robot()\nwhile True:\n    print('tick')\n    time.sleep(1)\n"
ANSI = "\x1b["
README = Path(__file__).resolve().parent.parent / "README.md"
PROGRESS_LINE = re.compile(r"robocon: (\d+)% \((\d+) of (\d+) s simulated, (\d+\.\d) sim-s/s, ETA (\d+:\d\d:\d\d)\)")


def invoke(args, cwd, env=None):
    old = os.getcwd()
    os.chdir(cwd)
    try:
        return CliRunner().invoke(cli, args, env=env, catch_exceptions=False)
    finally:
        os.chdir(old)


def robocon_command(args, cwd, env=None, **kwargs):
    return subprocess.run([sys.executable, "-m", "robocon", *args], cwd=cwd, capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, timeout=120, **kwargs)


# -- colour ---------------------------------------------------------------------------------------


def test_colour_setting_follows_the_option_then_no_color_then_force_color():
    assert colour_setting("always", {"NO_COLOR": "1"}) is True
    assert colour_setting("never", {"FORCE_COLOR": "1"}) is False
    assert colour_setting("auto", {"NO_COLOR": "1", "FORCE_COLOR": "1"}) is False
    assert colour_setting(None, {"FORCE_COLOR": "1"}) is True
    assert colour_setting(None, {"FORCE_COLOR": "0"}) is True  # present and not empty, whatever its value
    assert colour_setting(None, {"NO_COLOR": ""}) is None      # empty: as if unset
    assert colour_setting(None, {"NO_COLOR": "", "FORCE_COLOR": ""}) is None
    assert colour_setting(None, {}) is None                    # each stream: coloured if a terminal


@pytest.mark.parametrize("args, env, coloured", [
    ([], {}, False),                                              # stdout is not a terminal
    ([], {"FORCE_COLOR": "1"}, True),
    ([], {"FORCE_COLOR": "1", "NO_COLOR": "1"}, False),
    (["--color", "always"], {"NO_COLOR": "1"}, True),
    (["--color", "never"], {"FORCE_COLOR": "1"}, False),
    (["--color", "auto"], {"FORCE_COLOR": "1"}, True),
])
def test_streamed_prints_are_coloured_as_asked(tmp_path, args, env, coloured):
    (tmp_path / "bot.py").write_text(HELLO)
    result = invoke(["record", "bot.py", "--duration", "1", *args], tmp_path, env={"NO_COLOR": None,
                                                                                    "FORCE_COLOR": None, **env})
    assert result.exit_code == 0, result.output
    line = next(line for line in result.stdout.splitlines() if "hello from 0" in line)
    if coloured:
        assert line == "\x1b[33m\x1b[1m[0   0.000]\x1b[0m hello from 0"  # zone 0 is yellow
    else:
        assert line == "[0   0.000] hello from 0"


def test_color_on_the_group_applies_to_the_command(tmp_path):
    (tmp_path / "bot.py").write_text(HELLO)
    result = invoke(["--color", "always", "record", "bot.py", "--duration", "1"], tmp_path,
                    env={"NO_COLOR": "1"})
    assert result.exit_code == 0 and f"{ANSI}33m" in result.stdout


# -- progress -------------------------------------------------------------------------------------


def test_progress_off_a_terminal_is_a_line_every_ten_percent(tmp_path):
    (tmp_path / "bot.py").write_text(HELLO)
    result = invoke(["record", "bot.py", "--duration", "10", "-q"], tmp_path)
    assert result.exit_code == 0, result.output
    lines = [line for line in result.stderr.splitlines() if "% (" in line]
    assert len(lines) == 10 and result.stderr.splitlines() == lines
    for k, line in enumerate(lines, 1):
        found = PROGRESS_LINE.fullmatch(line)
        assert found, line
        assert found.group(1, 2, 3) == (str(10 * k), str(k), "10") and float(found.group(4)) > 0
    assert lines[-1].endswith("ETA 0:00:00)")
    assert ANSI not in result.stderr


def test_progress_lines_say_the_percentage_reached_when_a_second_covers_several_tenths(tmp_path):
    (tmp_path / "bot.py").write_text(HELLO)
    result = invoke(["record", "bot.py", "--duration", "3", "-q"], tmp_path)
    assert [line.split("%")[0] for line in result.stderr.splitlines()] == [
        "robocon: 33", "robocon: 67", "robocon: 100"]  # 1 s, 2 s and 3 s of a 3 s match


def run_on_a_terminal(args, cwd, env=None):
    """Run robocon with stdout and stderr on one pseudo-terminal; (exit status, all it wrote)."""
    master, slave = pty.openpty()
    env = {**os.environ, "TERM": "xterm", "COLUMNS": "120", **(env or {})}
    for name in ("NO_COLOR", "FORCE_COLOR"):
        if env.get(name) is None:
            env.pop(name, None)
    proc = subprocess.Popen([sys.executable, "-m", "robocon", *args], cwd=cwd, stdin=subprocess.DEVNULL,
                            stdout=slave, stderr=slave, env=env)
    os.close(slave)
    out = b""
    while True:
        try:
            chunk = os.read(master, 1 << 16)
        except OSError:  # EIO: the other side is closed
            break
        if not chunk:
            break
        out += chunk
    os.close(master)
    return proc.wait(timeout=60), out.decode("utf-8", "replace")


def test_progress_on_a_terminal_is_a_bar_with_percent_rate_and_eta(tmp_path):
    (tmp_path / "tick.py").write_text(TICKER)
    status, out = run_on_a_terminal(["record", "tick.py", "--duration", "20"], tmp_path, {"NO_COLOR": None})
    assert status == 0, out
    assert re.search(r"\x1b\[[0-9;]*33m", out)  # a terminal gets colour (zone 0's yellow)
    plain = re.sub(r"\x1b\[[0-9;]*m", "", out)
    bars = re.findall(r"recording \S* +(\d+)% +(\d+)/20 s +(\S+) sim-s/s ETA (\S+)", plain)
    assert len(bars) >= 3, plain
    assert bars[-1][:2] == ("100", "20") and int(bars[0][0]) < 100
    assert all(float(rate) > 0 for _, _, rate, _ in bars if rate != "...")
    assert any(rate != "..." for _, _, rate, _ in bars)
    assert all(re.fullmatch(r"\d:\d\d:\d\d|-:--:--", eta) for *_, eta in bars)
    # every tick is on a line of its own, above the bar: the bar's line was cleared before it
    ticks = re.findall(r"(^|\n|\x1b\[2K|.)\[0 +(\d+)\.\d+\] tick", plain)
    assert [int(t) for _, t in ticks] == list(range(20))
    assert all(before in ("", "\n", "\x1b[2K") for before, _ in ticks), ticks
    # the bar is gone once the match is over: the score table follows it
    assert re.search(r"\x1b\[2Kmatch\.mcap: 20 s match, seed 0, complete", plain)


def test_progress_bar_obeys_no_color(tmp_path):
    (tmp_path / "tick.py").write_text(TICKER)
    status, out = run_on_a_terminal(["record", "tick.py", "--duration", "3"], tmp_path, {"NO_COLOR": "1"})
    assert status == 0 and "sim-s/s" in out
    assert not re.search(r"\x1b\[[0-9;]*m", out), out  # cursor movement only, no colour


# -- robocon new ----------------------------------------------------------------------------------


def test_new_copies_the_examples_and_a_match_that_records(tmp_path):
    done = robocon_command(["new", "team"], tmp_path)
    assert done.returncode == 0, done.stderr
    team = tmp_path / "team"
    names = sorted(p.name for p in team.iterdir())
    assert names == sorted(["arena_map.py", "drive.py", "hello2019.py", "motion.py", "position.py",
                            "prospector.py", "square.py", "match.toml"])
    for name in names:
        assert (team / name).read_bytes() == examples.path(name).read_bytes()
    assert "cd team && robocon record --match match.toml" in done.stdout
    # the folder is a team's own: its match records from there, with its own copies
    recorded = robocon_command(["record", "--match", "match.toml", "--duration", "2", "-q"], team)
    assert recorded.returncode == 0, recorded.stderr
    log = read_match(team / "match.mcap")
    assert [r.program for r in log.scene.robots] == ["square.py", "prospector.py"]
    assert {"square.py", "drive.py", "prospector.py", "motion.py"} <= set(log.sources)


def test_new_never_overwrites(tmp_path):
    (tmp_path / "square.py").write_text("# mine\n")
    done = robocon_command(["new"], tmp_path)  # the current folder
    assert done.returncode == 2
    assert done.stderr.splitlines() == [
        "robocon: error: square.py: already exists; robocon new does not overwrite files (choose an empty folder)"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["square.py"]  # nothing else written either
    assert (tmp_path / "square.py").read_text() == "# mine\n"


def test_new_into_a_path_that_is_a_file(tmp_path):
    (tmp_path / "taken").write_text("x")
    done = robocon_command(["new", "taken"], tmp_path)
    assert done.returncode == 2 and len(done.stderr.splitlines()) == 1
    assert done.stderr.startswith("robocon: error: ") and "taken" in done.stderr


# -- the viewer: --open, a bad host ---------------------------------------------------------------


@pytest.fixture(scope="module")
def match_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("replay")
    (folder / "bot.py").write_text(HELLO)
    done = robocon_command(["record", "bot.py", "--duration", "1", "-q"], folder)
    assert done.returncode == 0, done.stderr
    return folder / "match.mcap"


def test_replay_open_opens_the_browser_at_the_viewer(match_file, tmp_path):
    # Python's webbrowser runs $BROWSER with the URL: a stand-in browser writes down what it got.
    opened = tmp_path / "opened.txt"
    browser = tmp_path / "browser"
    browser.write_text(f"#!/bin/sh\necho \"$1\" > {opened}\n")
    browser.chmod(0o755)
    proc = subprocess.Popen([sys.executable, "-m", "robocon", "replay", str(match_file), "--port", "0", "--open"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "BROWSER": str(browser)})
    try:
        line = proc.stdout.readline()
        url = re.search(r"viewer at (http://127\.0\.0\.1:\d+)", line).group(1)
        deadline = time.monotonic() + 30
        while not (opened.exists() and opened.read_text().strip()) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert opened.read_text().strip() == url
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0


@pytest.mark.parametrize("command", ["replay", "run"])
def test_a_bad_host_is_one_line_and_exit_2(match_file, tmp_path, command):
    args = [str(match_file)] if command == "replay" else ["-q", "-o", str(tmp_path / "m.mcap"), "--duration", "1"]
    done = robocon_command([command, *args, "--host", "999.1.1.1", "--port", "0"], tmp_path)
    assert done.returncode == 2
    assert len(done.stderr.splitlines()) == 1, done.stderr
    assert done.stderr.startswith("robocon: error: cannot listen on 999.1.1.1: ")
    # an address that is not this machine's
    done = robocon_command([command, *args, "--host", "192.0.2.1", "--port", "0"], tmp_path)
    assert done.returncode == 2 and done.stderr.splitlines() == [
        "robocon: error: cannot listen on 192.0.2.1: Cannot assign requested address"]


# -- --version, completion, usage errors -----------------------------------------------------------


def test_version_names_the_runtime_that_decides_the_bytes(match_file, tmp_path):
    done = robocon_command(["--version"], tmp_path)
    assert done.returncode == 0
    here = runtime_versions()
    assert done.stdout.splitlines() == [
        f"robocon {robocon.__version__}",
        f"Python {here['python']}, pymunk {here['pymunk']}, numpy {here['numpy']}, fissix {here['fissix']} "
        "(a match file's bytes depend on these versions too)"]
    # the same versions a match file records
    assert read_match(match_file).inputs["runtime"] == here


def test_shell_completion_works_as_documented(tmp_path):
    script = robocon_command([], tmp_path, env={"_ROBOCON_COMPLETE": "bash_source"})
    assert script.returncode == 0 and "complete -o nosort -F _robocon_completion robocon" in script.stdout
    words = robocon_command([], tmp_path, env={"_ROBOCON_COMPLETE": "bash_complete", "COMP_WORDS": "robocon re",
                                               "COMP_CWORD": "1"})
    assert words.stdout.split() == ["plain,record", "plain,replay"]
    options = robocon_command([], tmp_path, env={"_ROBOCON_COMPLETE": "bash_complete",
                                                 "COMP_WORDS": "robocon record --col", "COMP_CWORD": "2"})
    assert options.stdout.split() == ["plain,--color"]
    readme = README.read_text()
    for shell in ("bash_source", "zsh_source", "fish_source"):
        assert f"_ROBOCON_COMPLETE={shell} robocon" in readme


@pytest.mark.parametrize("args, needles, where", [
    (["record", "--bogus"], ["No such option", "--bogus"], "robocon record"),
    (["record", "--seed", "abc"], ["Invalid value for '--seed'", "'abc' is not a valid integer"], "robocon record"),
    (["recrod"], ["No such command 'recrod'"], "robocon"),
    (["info"], ["Missing argument 'FILE'"], "robocon info"),
    (["--color", "pink", "info", "m.mcap"], ["Invalid value for '--color'", "'pink' is not one of 'auto', 'always', "
                                            "'never'"], "robocon"),
])
def test_usage_errors_are_one_line_in_the_one_style(tmp_path, args, needles, where):
    done = robocon_command(args, tmp_path)
    assert done.returncode == 2 and done.stdout == ""
    (line,) = done.stderr.splitlines()
    assert line.startswith("robocon: error: ") and line.endswith(f" (see '{where} --help')"), line
    assert all(needle in line for needle in needles), line
    assert "Usage:" not in done.stderr


def test_verify_says_first_when_the_file_was_recorded_under_another_runtime(match_file, tmp_path):
    from robocon.formats import schema as S
    from test_verify import edit_json, rewrite

    here = runtime_versions()
    other = rewrite(match_file, tmp_path / "py313.mcap",
                    edit_json(S.INPUTS, lambda t, o: True, lambda o: o["runtime"].update(python="3.13.1")))
    result = invoke(["verify", str(other), "--yes"], tmp_path)  # not recorded here: --yes runs it
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0] == (f"{other}: recorded under Python 3.13.1; this is Python {here['python']}: the numbers "
                        "may differ in the last digits, and the re-simulation with them")
    assert lines.count(lines[0]) == 1 and "identical" in lines[-1]
