"""The command line as a user types it (SPEC 8)."""

import json
import os
import signal
import subprocess
import sys
import time

from click.testing import CliRunner

from robocon.cli import cli

HELLO = "import robot\nR = robot.Robot()\nprint('hello from', R.zone)\n"


def run(args, cwd):
    old = os.getcwd()
    os.chdir(cwd)
    try:
        return CliRunner().invoke(cli, args, catch_exceptions=False)
    finally:
        os.chdir(old)


def test_record_program_streams_prints_and_scores(tmp_path):
    (tmp_path / "bot.py").write_text(HELLO)
    result = run(["record", "bot.py", "--duration", "2"], tmp_path)
    assert result.exit_code == 0, result.output
    assert "[0   0.000] hello from 0" in result.output
    assert "match.mcap: 2 s match, seed 0, complete" in result.output
    assert "0 yellow" in result.output and "bot.py  finished (exit code 0)" in result.output
    assert (tmp_path / "match.mcap").is_file() and not (tmp_path / "match.mcap.partial").exists()


def test_record_json_is_the_info_json(tmp_path):
    (tmp_path / "bot.py").write_text(HELLO + "x = 1 / 0\n")
    result = run(["record", "bot.py", "bot.py", "--duration", "1", "--seed", "5", "--json", "-o", "m.mcap"], tmp_path)
    assert result.exit_code == 0
    summary = json.loads(result.stdout)           # stdout holds only the JSON
    assert summary["seed"] == 5 and summary["duration"] == 1.0
    assert summary["scores"] == {"0": 0, "1": 0, "2": 0, "3": 0}
    assert [r["zone"] for r in summary["robots"]] == [0, 1]
    robot = summary["robots"][0]
    assert robot["program"] == "bot.py" and robot["status"] == "crashed"
    assert {k: robot["error"][k] for k in ("type", "file", "line")} == {
        "type": "ZeroDivisionError", "file": "bot.py", "line": 4}
    info = run(["info", "m.mcap", "--json"], tmp_path)
    assert json.loads(info.stdout) == summary


def test_quiet_hides_prints(tmp_path):
    (tmp_path / "bot.py").write_text(HELLO)
    result = run(["record", "bot.py", "--duration", "1", "-q"], tmp_path)
    assert "hello from" not in result.output


def test_bad_inputs_are_one_line_and_exit_2(tmp_path):
    (tmp_path / "bot.py").write_text(HELLO)
    (tmp_path / "m.toml").write_text('seed = 1\n[[robots]]\nprogram = "bot.py"\nzoen = 1\n')
    (tmp_path / "junk.mcap").write_bytes(b"this is not a match file")
    cases = [
        (["record", "--match", "m.toml"], "zoen", "did you mean 'zone'"),
        (["record", "missing.py"], "missing.py", ""),
        (["record", "bot.py", "--match", "m.toml"], "not both", ""),
        (["info", "junk.mcap"], "junk.mcap", ""),
        (["info", "nothing-here.mcap"], "nothing-here.mcap", ""),
        (["record", "bot.py", "-o", "no/such/dir/m.mcap"], "no/such/dir/m.mcap", ""),
    ]
    for args, *needles in cases:
        result = run(args, tmp_path)
        assert result.exit_code == 2, (args, result.output)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in result.output, (args, result.output)
        for needle in needles:
            assert needle in lines[0], (args, lines[0])


def test_no_arguments_records_the_demo(tmp_path):
    result = run(["record", "-q", "--duration", "20"], tmp_path)
    assert result.exit_code == 0, result.output
    summary = json.loads(run(["info", "match.mcap", "--json"], tmp_path).stdout)
    assert [r["program"] for r in summary["robots"]] == ["prospector.py"] * 4
    # Each demo robot leaves its zone for its point within the first 20 s.
    left = {b["team"] for b in summary["breakdown"] if b["for"] == "left zone"}
    assert left == {0, 1, 2, 3}


def test_ctrl_c_finishes_the_file(tmp_path):
    (tmp_path / "spin.py").write_text("import robot\nR = robot.Robot()\nwhile True:\n    pass\n")
    proc = subprocess.Popen([sys.executable, "-m", "robocon", "record", "spin.py", "-q", "-o", "i.mcap"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not _flushed(tmp_path / "i.mcap.partial", 1):
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted at" in err
    summary = json.loads(run(["info", "i.mcap", "--json"], tmp_path).stdout)
    assert summary["complete"] is False and 0 < summary["recorded_until"] < 180
    assert summary["status"] == "interrupted"


def test_every_error_of_robocons_own_has_one_base_and_an_exit_status():
    from robocon.engine.config import ConfigError
    from robocon.formats.errors import RoboconError
    from robocon.formats.reader import MatchFileError
    from robocon.supervisor import RecordingFailed
    from robocon.viewer.server import ViewerError

    statuses = {cls.__name__: cls.exit_status for cls in (ConfigError, MatchFileError, ViewerError, RecordingFailed)}
    assert statuses == {"ConfigError": 2, "MatchFileError": 2, "ViewerError": 2, "RecordingFailed": 1}
    assert all(issubclass(cls, RoboconError) for cls in (ConfigError, MatchFileError, ViewerError, RecordingFailed))


def _flushed(partial, seconds):
    """Whether the recording into `partial` has flushed `seconds` simulated seconds."""
    from robocon.formats.reader import read_match

    try:
        return read_match(partial).recorded_until >= seconds
    except Exception:    # noqa: BLE001 - not there yet, or caught mid-chunk
        return False
