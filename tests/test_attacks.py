"""The attacks of issue 16 from the command line: each is a small program in tests/attacks/,
recorded with `robocon record` beside a bystander (good.py). Each asserts that the bystander's
output is untouched to the nanosecond, that the attack is stopped and named at its own line, and
that the file is whole (complete, and re-simulated identically by `robocon verify`)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from robocon.formats.reader import read_match

ATTACKS = Path(__file__).parent / "attacks"
# good.py: Robot() is one API call (20 us), then each turn of its loop one iteration (2 us), a
# print (50 us) and a 0.5 s sleep: "alive i" at 22 us + i * 500.052 ms.
BYSTANDER = [(22_000 + i * 500_052_000, f"alive {i}") for i in range(8)]


def record(tmp_path, *programs, args=(), duration=4, timeout=120):
    """`robocon record good.py <programs>` in tmp_path: (completed process, summary, match log)."""
    for name in ("good.py", *programs):
        shutil.copy(ATTACKS / name, tmp_path / name)
    proc = subprocess.run(
        [sys.executable, "-m", "robocon", "record", "good.py", *programs, "--duration", str(duration),
         "-o", "match.mcap", "--json", *args],
        cwd=tmp_path, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["status"] == "complete"
    log = read_match(tmp_path / "match.mcap")
    assert [(line.t_ns, line.text) for line in log.logs if line.zone == 0] == BYSTANDER
    assert not (tmp_path / "match.mcap.partial").exists()
    return proc, summary, log


def verify(tmp_path, *args):
    proc = subprocess.run([sys.executable, "-m", "robocon", "verify", "match.mcap", *args], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "identical" in proc.stdout


def lines(log, zone, stream="stdout"):
    return [(round(line.t_ns / 1e9, 3), line.text) for line in log.logs if line.zone == zone and line.stream == stream]


def error_of(summary, zone=1):
    robot = summary["robots"][zone]
    assert robot["status"] == "crashed"
    return robot["error"]["type"], robot["error"]["file"], robot["error"]["line"], robot["error"]["message"]


@pytest.mark.parametrize("program, line, error, says", [
    ("fork.py", 7, "PermissionError", "os.fork(): a robot program cannot start other processes"),
    ("multiproc.py", 8, "PermissionError", "multiprocessing: a robot program cannot start other processes"),
])
def test_a_second_process_is_refused_at_the_call(tmp_path, program, line, error, says):
    proc, summary, log = record(tmp_path, program)
    kind, file, at, message = error_of(summary)
    assert (kind, file, at) == (error, program, line) and message.startswith(says)
    # Nothing ran in a second copy of the simulator or a child: no line after the refused call.
    assert lines(log, 1) == []
    assert "forked" not in proc.stdout + proc.stderr and "child" not in proc.stdout + proc.stderr
    if os.path.isdir("/proc"):
        # No process is left in the recording's folder (a fork would outlive the command).
        assert [pid for pid in os.listdir("/proc") if pid.isdigit() and _cwd(pid) == str(tmp_path)] == []
    verify(tmp_path)


def _cwd(pid):
    try:
        return os.readlink(f"/proc/{pid}/cwd")
    except OSError:
        return None


def test_a_thread_is_refused_and_runs_nothing(tmp_path):
    proc, summary, log = record(tmp_path, "start_thread.py")
    kind, file, at, message = error_of(summary)
    assert (kind, file, at) == ("RuntimeError", "start_thread.py", 7)
    assert message.startswith("_thread.start_new_thread(): threads cannot run in the simulator")
    assert lines(log, 1) == []            # neither "from a thread" nor "after"


def test_signal_alarm_is_refused_and_the_match_lives(tmp_path):
    proc, summary, log = record(tmp_path, "alarm.py")
    kind, file, at, message = error_of(summary)
    assert (kind, file, at) == ("PermissionError", "alarm.py", 6)
    assert message.startswith("signal.alarm(): a robot program cannot send or schedule signals")


def test_asyncio_runs_on_the_simulated_clock(tmp_path):
    proc, summary, log = record(tmp_path, "asyncio_sleep.py")
    assert summary["robots"][1]["status"] == "finished"
    # Two tasks sleeping 0.5 s and 1.5 s, gathered: each line at its simulated time (the
    # epoch's last three digits of seconds: 400.000 at the start), then "done" at 3 s.
    assert [text for _, text in lines(log, 1)] == ["fast 0 400.0", "slow 0 400.0", "fast 1 400.5", "fast 2 401.0",
                                                   "slow 1 401.5", "fast 3 401.501", "done"]
    assert [t for t, _ in lines(log, 1)] == [0.0, 0.0, 0.5, 1.0, 1.5, 1.501, 3.0]
    verify(tmp_path)


def test_assigning_sys_stdout_changes_only_that_robot(tmp_path):
    proc, summary, log = record(tmp_path, "swap_stdout.py")
    assert summary["robots"][1]["status"] == "running"
    # Its own output went to /dev/null, then back to its log; redirect_stdout caught its own
    # print and nothing of the bystander's ("alive 2" and "alive 3" were printed meanwhile).
    assert lines(log, 1) == [(0.0, "before"), (1.0, "back"), (2.0, "buffer held 'captured\\n'")]
    assert lines(log, 1, "stderr") == []
    # The terminal got every line of the bystander too (--json streams prints to stderr).
    assert [f"[0 {t / 1e9:7.3f}] {text}" in proc.stderr for t, text in BYSTANDER] == [True] * 8
    verify(tmp_path)


def test_exec_eval_and_compile_cost_simulated_time(tmp_path):
    proc, summary, log = record(tmp_path, "exec_loop.py")
    # 100,000 iterations at 2 us each, plus the 10 us clock read between the two time.time().
    assert [text for _, text in lines(log, 1)] == ["exec 0.20001", "eval 0.20001", "compile 0.20001"]


@pytest.mark.parametrize("hoarder, said, line", [("hoard.py", "hoarded", 12), ("sip.py", "sipped", 13)])
def test_a_hoarder_fails_at_its_own_line_and_the_others_still_allocate(tmp_path, hoarder, said, line):
    # 768 MB shared by three robots: 256 MB each. The hoarder takes all of its share it can in
    # 10 MB blocks and keeps it (in one turn, or one block a turn: its share holds across its
    # turns); at 1 s the robot beside it allocates 100 MB at once, which fails if the cap is the
    # whole match's (the hoarder took it all).
    proc, summary, log = record(tmp_path, hoarder, "big.py", args=("--memory-limit", "768"))
    [(_, hoarded)] = lines(log, 1)
    # its program and what it imported took a few MB of its share
    assert hoarded.startswith(said + " ") and 200 <= int(hoarded.split()[1]) <= 250, hoarded
    kind, file, at, message = error_of(summary)
    assert (kind, file, at) == ("MemoryError", hoarder, line)
    assert message.startswith("robot 1 ran out of its share of memory: 256 MB (the memory limit of 768 MB "
                              "shared by 3 robots")
    assert [robot["status"] for robot in summary["robots"]] == ["running", "crashed", "finished"]
    assert lines(log, 2) == [(1.0, "allocated 100 MB"), (1.5, "still here")]
    verify(tmp_path, "--memory-limit", "768")


def test_garbage_collected_in_another_robots_turn_is_credited_to_the_robots(tmp_path):
    # 768 MB shared by three robots: 256 MB each. The churner makes a 50 MB cycle and drops it,
    # twelve times: only the garbage collector frees it, and it runs where allocations pile up:
    # mostly in the keeper's turns. Were the churner charged every 50 MB it made and never
    # credited what the collector gave back elsewhere, its sixth block would fail.
    proc, summary, log = record(tmp_path, "keeper.py", "churn.py", args=("--memory-limit", "768"))
    assert [robot["status"] for robot in summary["robots"]] == ["running", "finished", "finished"], summary
    assert [text for _, text in lines(log, 2)] == ["churned 12 x 50 MB"]
