"""Nothing is lost: a recording that cannot finish normally still leaves a readable file."""

import json
import os
import signal
import subprocess
import sys
import time

from click.testing import CliRunner

from robocon.cli import cli

from conftest import recording_processes

GOOD = "import time\nimport robot\nR = robot.Robot()\nwhile True:\n    print('alive')\n    time.sleep(1)\n"


def robocon(args, cwd, timeout=120):
    return subprocess.run([sys.executable, "-m", "robocon", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


def info(path):
    result = CliRunner().invoke(cli, ["info", str(path), "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_backstop_names_the_stuck_line(tmp_path):
    # sum() over an endless iterator is one C call that never returns: no simulated time passes,
    # so only the wall clock can end it.
    (tmp_path / "good.py").write_text(GOOD)
    (tmp_path / "stuck.py").write_text("import itertools, time\nimport robot\nR = robot.Robot()\ntime.sleep(3)\n"
                                       "total = sum(itertools.count())\n")
    done = robocon(["record", "good.py", "stuck.py", "--wall-limit", "2", "-q", "-o", "m.mcap"], tmp_path)
    assert done.returncode == 1, done.stderr
    assert "robot 1's turn" in done.stderr and "stuck.py:5" in done.stderr
    summary = info(tmp_path / "m.mcap")
    assert summary["complete"] is False and summary["status"] == "aborted"
    assert summary["abort"]["file"] == "stuck.py" and summary["abort"]["line"] == 5
    # Finished up to its last whole second before the stuck call (at 3 s).
    assert 2 <= summary["recorded_until"] <= 3
    assert not (tmp_path / "m.mcap.partial").exists()


def test_os_exit_is_a_robot_fault_not_the_end(tmp_path):
    (tmp_path / "good.py").write_text(GOOD)
    (tmp_path / "quit.py").write_text("import os, time\nimport robot\nR = robot.Robot()\ntime.sleep(1)\n"
                                      "try:\n    os._exit(4)\nexcept BaseException:\n    print('caught')\n")
    done = robocon(["record", "good.py", "quit.py", "--duration", "4", "--json"], tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    quitter = summary["robots"][1]
    assert quitter["status"] == "finished" and quitter["exit_code"] == 4
    assert summary["robots"][0]["status"] == "running"


def test_memory_hog_gets_a_memory_error(tmp_path):
    (tmp_path / "good.py").write_text(GOOD)
    (tmp_path / "hog.py").write_text("import robot\nR = robot.Robot()\nheap = []\nwhile True:\n"
                                     "    heap.append(bytearray(10**7))\n")
    done = robocon(["record", "good.py", "hog.py", "--duration", "3", "--memory-limit", "256", "--json"], tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    hog = summary["robots"][1]
    assert hog["status"] == "crashed" and hog["error"]["type"] == "MemoryError"
    assert (hog["error"]["file"], hog["error"]["line"]) == ("hog.py", 5)
    assert summary["robots"][0]["status"] == "running"


def _spin_recording(tmp_path):
    (tmp_path / "spin.py").write_text("import robot\nR = robot.Robot()\nwhile True:\n    pass\n")
    proc = subprocess.Popen([sys.executable, "-m", "robocon", "record", "spin.py", "-q", "-o", "k.mcap"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (tmp_path / "k.mcap.partial").exists():
        time.sleep(0.1)
    time.sleep(3)     # a few simulated seconds flushed
    return proc


def test_simulation_killed_is_finished_as_aborted(tmp_path):
    proc = _spin_recording(tmp_path)
    os.kill(recording_processes(proc.pid)["simulation"], signal.SIGKILL)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert "killed by signal 9" in err
    summary = info(tmp_path / "k.mcap")
    assert summary["status"] == "aborted" and summary["recorded_until"] >= 1


def test_everything_killed_leaves_a_partial_that_opens(tmp_path):
    proc = _spin_recording(tmp_path)
    workers = recording_processes(proc.pid)
    os.kill(proc.pid, signal.SIGKILL)
    for pid in workers.values():
        os.kill(pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    partial = tmp_path / "k.mcap.partial"
    assert partial.exists() and not (tmp_path / "k.mcap").exists()
    summary = info(partial)
    assert summary["complete"] is False and summary["recorded_until"] >= 1
    assert summary["status"] == "truncated"


def test_info_says_why_a_recording_was_aborted(tmp_path):
    (tmp_path / "stuck.py").write_text("import itertools\nimport robot\nR = robot.Robot()\nsum(itertools.count())\n")
    assert robocon(["record", "stuck.py", "--wall-limit", "1", "-q"], tmp_path).returncode == 1
    shown = robocon(["info", "match.mcap"], tmp_path)
    assert shown.returncode == 0
    assert "aborted: robot 0's turn ran over 1 s of CPU time at stuck.py:4" in shown.stdout
