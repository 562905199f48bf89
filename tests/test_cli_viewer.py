"""`robocon replay` and `robocon run` as a user types them (SPEC 8 and 9)."""

import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path


def start(args, cwd):
    return subprocess.Popen([sys.executable, "-m", "robocon", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait_for(stream, pattern, timeout=60):
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        line = stream.readline()
        if not line:
            break
        seen.append(line)
        found = re.search(pattern, line)
        if found:
            return found
    raise AssertionError(f"{pattern!r} not in {seen}")


def test_replay_serves_and_stops_on_ctrl_c(tmp_path):
    (tmp_path / "bot.py").write_text("import robot\nR = robot.Robot()\nprint('hi')\n")
    subprocess.run([sys.executable, "-m", "robocon", "record", "bot.py", "--duration", "2", "-q"], cwd=tmp_path,
                   check=True, capture_output=True)
    proc = start(["replay", "match.mcap", "--port", "0"], tmp_path)
    url = wait_for(proc.stdout, r"(http://127\.0\.0\.1:\d+)").group(1)
    page = urllib.request.urlopen(url, timeout=10).read()
    assert b"<html" in page.lower()
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=30) == 0


def test_replay_port_in_use_is_one_line(tmp_path):
    (tmp_path / "bot.py").write_text("import robot\nR = robot.Robot()\n")
    subprocess.run([sys.executable, "-m", "robocon", "record", "bot.py", "--duration", "1", "-q"], cwd=tmp_path,
                   check=True, capture_output=True)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        done = subprocess.run([sys.executable, "-m", "robocon", "replay", "match.mcap", "--port", str(port)],
                              cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"robocon: error: port {port} on 127.0.0.1 is in use; choose another with --port "
        f"(or --port 0 for any free port)"]


def test_replay_bad_file(tmp_path):
    (tmp_path / "junk.mcap").write_bytes(b"\x89MCAP0\r\n garbage")
    done = subprocess.run([sys.executable, "-m", "robocon", "replay", "junk.mcap", "--port", "0"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "junk.mcap" in done.stderr and len(done.stderr.strip().splitlines()) == 1


def test_replay_of_two_files_serves_both_and_a_bad_second_is_one_line(tmp_path):
    for name, text in (("a", "hi"), ("b", "ho")):
        (tmp_path / f"{name}.py").write_text(f"import robot\nR = robot.Robot()\nprint({text!r})\n")
        subprocess.run([sys.executable, "-m", "robocon", "record", f"{name}.py", "--duration", "1", "-q",
                        "-o", f"{name}.mcap"], cwd=tmp_path, check=True, capture_output=True)
    proc = start(["replay", "a.mcap", "b.mcap", "--port", "0"], tmp_path)
    url = wait_for(proc.stdout, r"(http://127\.0\.0\.1:\d+)").group(1)
    assert b"<html" in urllib.request.urlopen(url, timeout=10).read().lower()
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=30) == 0
    (tmp_path / "junk.mcap").write_bytes(b"\x89MCAP0\r\n garbage")
    done = subprocess.run([sys.executable, "-m", "robocon", "replay", "a.mcap", "junk.mcap", "--port", "0"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "junk.mcap" in done.stderr and len(done.stderr.strip().splitlines()) == 1


def test_run_records_the_same_file_as_record(tmp_path):
    (tmp_path / "bot.py").write_text("import time\nimport robot\nR = robot.Robot()\nR.motors[1] = R.motors[2] = 50\n"
                                     "time.sleep(1.5)\nprint('done')\n")
    proc = start(["run", "bot.py", "--duration", "3", "--speed", "8", "--port", "0", "-o", "live.mcap"], tmp_path)
    url = wait_for(proc.stderr, r"viewer at (http://127\.0\.0\.1:\d+)").group(1)
    assert b"<html" in urllib.request.urlopen(url, timeout=10).read().lower()
    if sys.platform == "linux":
        # The viewer's threads block Ctrl-C: it comes to the main thread, never to one of them
        # while robocon.spawn ignores it (it would be lost, and the match would go on).
        others = [tid for tid in os.listdir(f"/proc/{proc.pid}/task") if int(tid) != proc.pid]
        assert len(others) >= 2, others
        for tid in others:
            status = dict(line.split(":\t", 1) for line in Path(f"/proc/{proc.pid}/task/{tid}/status").read_text()
                          .splitlines() if ":\t" in line)
            assert int(status["SigBlk"], 16) & (1 << (signal.SIGINT - 1)), (tid, status["Name"])
    wait_for(proc.stderr, r"match over")
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0
    assert "[0   1.500] done" in out or "done" in out
    subprocess.run([sys.executable, "-m", "robocon", "record", "bot.py", "--duration", "3", "-q", "-o", "rec.mcap"],
                   cwd=tmp_path, check=True, capture_output=True)
    # Paced or not, the same inputs give the same file.
    assert (tmp_path / "live.mcap").read_bytes() == (tmp_path / "rec.mcap").read_bytes()
