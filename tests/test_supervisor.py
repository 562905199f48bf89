"""The supervised recording from the command line: whatever happens to the robots, the processes,
the terminal or the disk, the match file is finished (complete, interrupted or aborted and naming
the robot at fault), nothing prints a traceback, and the file is out of the robots' reach.

Each case runs `python -m robocon record` as a user would, with the small programs of
tests/faults/. A signal "from the terminal" goes to the command's whole process group, as the
terminal sends it; the command runs in a session of its own so that the test can do that.
"""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from robocon.engine import confine
from robocon.engine.config import load_match, match_from_programs, with_overrides
from robocon.engine.match import run_match
from robocon.formats.reader import read_match
from robocon.formats.units import NS

from conftest import fault_programs, recording_processes, wait_for_seconds


def start(args, cwd, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "robocon", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, **kwargs)


def robocon(args, cwd, timeout=300, **kwargs):
    return subprocess.run([sys.executable, "-m", "robocon", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, **kwargs)


def summary(path):
    done = robocon(["info", str(path), "--json"], Path(path).parent)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def no_traceback(*texts):
    for text in texts:
        assert "Traceback" not in text and "Error:" not in text.replace("robocon: error:", ""), text


def only_files(folder, *names):
    """The folder holds exactly the programs and these match files: no .partial, no staging."""
    left = sorted(p.name for p in folder.iterdir() if not p.name.endswith(".py"))
    assert left == sorted(names), left


def the_good_robot_went_on(path, until):
    """The well-behaved robot (tests/faults/good.py, zone 0) kept printing 'alive i' each second
    (at i s, plus the few microseconds its code is charged): the file holds every one of its
    lines before `until` seconds, and nothing else of it."""
    lines = [(line.t_ns, line.text) for line in read_match(path).logs if line.zone == 0]
    assert [text for _, text in lines] == [f"alive {i}" for i in range(len(lines))], lines
    assert all(i * NS <= t_ns < i * NS + NS // 100 for i, (t_ns, _) in enumerate(lines)), lines
    assert len(lines) >= until, lines


def finished_whole(path, status):
    """The file is finished (result record, summary and index: every tool opens it whole), with
    `status`, and holds every simulated second up to where it says it ends."""
    log = read_match(path)
    assert not log.truncated and log.result is not None and log.result.status == status, (log.result, log.notes)
    assert log.complete == (status == "complete") and not log.notes, log.notes
    assert log.recorded_until == log.result.recorded_until
    assert [h.second for h in log.hashes] == list(range(1, int(log.recorded_until) + 1))
    return log


def gone(*pids, timeout=30):
    """Every one of these processes has ended."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not any(psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
                   for pid in pids):
            return True
        time.sleep(0.1)
    return False


# -- byte identity ---------------------------------------------------------------------------------


def test_record_writes_the_bytes_run_match_writes(tmp_path):
    # The file travels as writer calls from the simulation to the recording process: same bytes.
    programs = fault_programs(tmp_path, "good", "busy")
    (tmp_path / "crash.py").write_text("import time, robot\nR = robot.Robot()\nR.motors[1] = 40\n"
                                       "time.sleep(1.5)\nprint('bye')\nraise KeyError('x')\n")
    programs.append("crash.py")
    done = robocon(["record", *programs, "--duration", "4", "-q", "-o", "cli.mcap"], tmp_path)
    assert done.returncode == 0, done.stderr
    run_match(with_overrides(match_from_programs(programs, tmp_path), duration=4), tmp_path / "direct.mcap")
    assert (tmp_path / "cli.mcap").read_bytes() == (tmp_path / "direct.mcap").read_bytes()


@pytest.mark.parametrize("selectable", [True, False])
def test_what_a_recording_waits_on(monkeypatch, selectable):
    """robocon.recorder's _Waiting: one selector for a whole job on POSIX, multiprocessing's
    wait() where pipes cannot be selected; what is ready, and nothing once dropped."""
    from multiprocessing import Pipe

    from robocon import recorder

    monkeypatch.setattr(recorder, "_SELECTABLE", selectable)
    (child, there), (cli, far) = Pipe(), Pipe()
    with recorder._Waiting(child, None, cli) as waiting:
        assert waiting.ready(0) == []
        there.send_bytes(b"W")
        assert waiting.ready(5) == [child]
        far.send(("stop",))
        assert sorted(waiting.ready(0), key=id) == sorted([child, cli], key=id)
        waiting.drop(cli)
        assert waiting.ready(0) == [child]
        assert child.recv_bytes() == b"W" and waiting.ready(0) == []


def test_demo_record_writes_the_bytes_run_match_writes(tmp_path):
    from robocon import examples

    done = robocon(["record", "--duration", "6", "-q", "-o", "cli.mcap"], tmp_path)
    assert done.returncode == 0, done.stderr
    run_match(with_overrides(load_match(examples.path("demo.toml")), duration=6), tmp_path / "direct.mcap")
    assert (tmp_path / "cli.mcap").read_bytes() == (tmp_path / "direct.mcap").read_bytes()


# -- hard crashes and stuck turns name the robot ------------------------------------------------------


@pytest.mark.parametrize("fault, reason", [("segfault", "Segmentation fault"), ("abort", "Aborted")])
def test_hard_crash_in_a_turn_names_the_robot(tmp_path, fault, reason):
    programs = fault_programs(tmp_path, "good", fault)
    done = robocon(["record", *programs, "-q", "-o", "m.mcap"], tmp_path)
    assert done.returncode == 1, done.stderr
    line = f"robot 1 crashed the simulation process ({reason}) at {fault}.py:7"
    assert said(done.stderr) == [f"robocon: aborted: {line}; m.mcap holds the match up to then"]
    s = summary(tmp_path / "m.mcap")
    assert s["status"] == "aborted" and s["recorded_until"] == 2.0
    assert s["abort"] == {"zone": 1, "file": f"{fault}.py", "line": 7, "message": line}
    finished_whole(tmp_path / "m.mcap", "aborted")
    the_good_robot_went_on(tmp_path / "m.mcap", 2)
    only_files(tmp_path, "m.mcap")


def stuck_robot_1(tmp_path, fault, line, how, *options, timeout=300):
    """Record good.py and tests/faults/FAULT.py with a 1.5 s limit, robot 1 stuck at FAULT.py:LINE:
    exit 1 with the one line saying HOW, the file finished as aborted there naming robot 1's
    file:line, and the good robot's lines up to then. Returns the file's summary."""
    programs = fault_programs(tmp_path, "good", fault)
    done = robocon(["record", *programs, *options, "-q", "-o", "m.mcap", "--wall-limit", "1.5"], tmp_path,
                   timeout=timeout)
    assert done.returncode == 1, done.stderr
    assert f"robot 1's turn {how} at {fault}.py:{line} in one call that never returned" in done.stderr, done.stderr
    s = summary(tmp_path / "m.mcap")
    assert (s["abort"]["zone"], s["abort"]["file"], s["abort"]["line"]) == (1, f"{fault}.py", line)
    finished_whole(tmp_path / "m.mcap", "aborted")
    the_good_robot_went_on(tmp_path / "m.mcap", s["recorded_until"])
    return s


def test_a_call_that_burns_cpu_ends_the_match_within_the_limit(tmp_path):
    s = stuck_robot_1(tmp_path, "burn", 7, "ran over 1.5 s of CPU time")
    assert s["recorded_until"] == 3.0


def test_a_call_that_blocks_ends_the_match_within_the_limit(tmp_path):
    started = time.monotonic()
    stuck_robot_1(tmp_path, "block", 7, "waited over 1.5 s")
    assert time.monotonic() - started < 60   # the recording and the checks of its file


def test_a_program_that_blocks_as_the_match_ends_is_named_and_the_file_finished(tmp_path):
    # The match over, each program still running is stopped and unwinds: a `finally:` that
    # blocks there is watched as a turn of that robot's (it hung the recording for good).
    s = stuck_robot_1(tmp_path, "lastword", 11, "waited over 1.5 s", "--duration", "2", timeout=120)
    assert s["recorded_until"] == 2.0


def test_a_suspended_recording_goes_on_and_blames_nobody(tmp_path):
    # Ctrl-Z, then fg, longer than the limit: the whole process group stopped, then continued.
    programs = fault_programs(tmp_path, "good", "busy")
    proc = start(["record", *programs, "--duration", "8", "-o", "m.mcap", "--wall-limit", "1"], tmp_path)
    wait_for_seconds(tmp_path, "m.mcap", 1)
    os.killpg(proc.pid, signal.SIGSTOP)
    time.sleep(3)
    os.killpg(proc.pid, signal.SIGCONT)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert summary(tmp_path / "m.mcap")["status"] == "complete"
    assert "worked 5" in out
    finished_whole(tmp_path / "m.mcap", "complete")
    the_good_robot_went_on(tmp_path / "m.mcap", 8)


def test_a_simulation_that_waits_for_the_cpu_blames_nobody(tmp_path):
    # Only the simulation stopped (as if the machine gave it no CPU), for longer than the limit,
    # in the middle of the busy robot's heavy turns.
    # slow.py's heavy turns never end, so the match cannot finish before the stops on a fast
    # machine; the simulated seconds stay few on a slow one.
    programs = fault_programs(tmp_path, "slow")
    proc = start(["record", *programs, "--duration", "30", "-q", "-o", "m.mcap", "--wall-limit", "1"],
                 tmp_path)
    sim = recording_processes(proc.pid)["simulation"]
    wait_for_seconds(tmp_path, "m.mcap", 1)
    stops = 0
    for _ in range(3):
        try:
            os.kill(sim, signal.SIGSTOP)
        except ProcessLookupError:    # a very fast machine finished the match: the stops so far count
            break
        time.sleep(1.5)
        os.kill(sim, signal.SIGCONT)
        stops += 1
        time.sleep(0.2)
    out, err = proc.communicate(timeout=300)
    assert stops >= 1, "the simulation ended before it could be stopped once"
    assert proc.returncode == 0, err
    assert summary(tmp_path / "m.mcap")["status"] == "complete"


# -- the terminal, the pipe and the processes -----------------------------------------------------------


PROGRESS_LINE = re.compile(r"robocon: \d+% \(\d+ of \d+ s simulated, [\d.]+ sim-s/s, ETA \d+:\d\d:\d\d\)")


def said(stderr):
    """stderr's lines without the 10 % progress lines that a recording off a terminal writes
    (issue 11): what the command said besides its progress."""
    return [line for line in stderr.strip().splitlines() if not PROGRESS_LINE.fullmatch(line)]


def assert_only_progress(stderr):
    """Off a terminal stderr carries the progress lines and nothing else."""
    assert stderr.splitlines(), "no progress lines on stderr"
    assert said(stderr) == [], stderr


def test_stdout_closed_by_head_leaves_a_complete_file(tmp_path):
    programs = fault_programs(tmp_path, "good")
    done = subprocess.run(f"{sys.executable} -m robocon record {programs[0]} --duration 6 -o m.mcap | head -2;"
                          " echo status ${PIPESTATUS[0]}", shell=True, executable="/bin/bash", cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.stdout.splitlines() == ["[0   0.000] alive 0", "[0   1.000] alive 1", "status 0"]
    assert_only_progress(done.stderr)
    assert summary(tmp_path / "m.mcap")["status"] == "complete"
    only_files(tmp_path, "m.mcap")


def test_sigpipe_does_not_end_a_recording(tmp_path):
    programs = fault_programs(tmp_path, "slow")
    proc = start(["record", *programs, "--duration", "4", "-o", "m.mcap"], tmp_path)
    wait_for_seconds(tmp_path, "m.mcap", 1)
    os.killpg(proc.pid, signal.SIGPIPE)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert_only_progress(err)
    assert summary(tmp_path / "m.mcap")["status"] == "complete"


@pytest.mark.parametrize("signame, status", [("SIGINT", 130), ("SIGHUP", 129), ("SIGTERM", 143)])
def test_a_signal_from_the_terminal_finishes_the_file(tmp_path, signame, status):
    programs = fault_programs(tmp_path, "slow")
    proc = start(["record", *programs, "-o", "m.mcap"], tmp_path)
    wait_for_seconds(tmp_path, "m.mcap", 2)
    os.killpg(proc.pid, getattr(signal, signame))
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == status, err
    s = summary(tmp_path / "m.mcap")
    assert s["status"] == "interrupted" and s["recorded_until"] >= 2
    no_traceback(out, err)
    if signame == "SIGHUP":
        assert said(err) == []  # the terminal is gone: nothing more is said
    else:
        assert said(err) == [f"robocon: interrupted at {s['recorded_until']:.2f} s; m.mcap holds "
                                            "the match up to then"]
    only_files(tmp_path, "m.mcap")


def in_pythons_own_start_up(proc, out, err):
    """A Ctrl-C that came before robocon's first line: Python's default, death by SIGINT or
    Python's own traceback from its start-up (site, finding robocon), with none of our code."""
    assert proc.returncode in (-signal.SIGINT, 1), (proc.returncode, err)
    assert out == "" and not re.search(r"[/\\]robocon[/\\]\w+\.py", err), err


@pytest.mark.parametrize("delay", [0.0, 0.3, 0.5, 0.8, 1.2, 2.0])
def test_ctrl_c_at_any_moment_is_one_line_and_130(tmp_path, delay):
    # From the moment robocon's own code runs (the interpreter's start-up, some tens of
    # milliseconds, is before any program's control: a Ctrl-C then ends the process as it would
    # any program, silently, and the shell reports 130 all the same).
    programs = fault_programs(tmp_path, "slow")
    proc = start(["record", *programs, "-o", "m.mcap"], tmp_path)
    time.sleep(delay)
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    if delay == 0.0 and proc.returncode != 130:
        in_pythons_own_start_up(proc, out, err)
    else:
        assert proc.returncode == 130, (out, err)
        (line,) = said(err)
        assert line == "robocon: interrupted" or line.startswith("robocon: interrupted at "), line
    # Either nothing was started, or the file is finished: never a stray .partial.
    left = [p.name for p in tmp_path.iterdir() if not p.name.endswith(".py")]
    assert left in ([], ["m.mcap"]), left
    if left:
        assert summary(tmp_path / "m.mcap")["status"] == "interrupted"


def test_ctrl_c_while_robocon_loads_is_one_line_and_130(tmp_path):
    # Ctrl-C in the first tenths of a second, many times: from robocon's first line on
    # (robocon/__main__.py catches it before any import) it is one line and 130; before it,
    # in Python's own start-up (site, finding robocon), Python's default applies, and its
    # traceback, if any, holds none of robocon's code.
    programs = fault_programs(tmp_path, "slow")
    outcomes = []
    for delay in [i * 0.02 for i in range(1, 16)]:
        proc = start(["record", *programs, "-o", "m.mcap"], tmp_path)
        time.sleep(delay)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
        if proc.returncode == 130:
            (line,) = said(err)
            assert line == "robocon: interrupted" or line.startswith("robocon: interrupted at "), line
            outcomes.append("robocon")
        else:
            in_pythons_own_start_up(proc, out, err)
            outcomes.append("python")
        left = [p.name for p in tmp_path.iterdir() if not p.name.endswith(".py")]
        assert left in ([], ["m.mcap"]), left
        if left:
            assert summary(tmp_path / "m.mcap")["status"] == "interrupted"
            (tmp_path / "m.mcap").unlink()
    assert "robocon" in outcomes, outcomes


CTRL_C_WHILE_STARTING = """
import os, signal, sys, time
from multiprocessing import get_context
from robocon import spawn
got = []
signal.signal(signal.SIGINT, lambda *_: got.append(1))
ctx = get_context("spawn")
real_start, real_mask = ctx.Process.start, signal.pthread_sigmask
def start_with_ctrl_c(self):
    if sys.argv[1] == "while starting":
        os.kill(os.getpid(), signal.SIGINT)
    real_start(self)
def mask_then_ctrl_c(how, signals):   # robocon.spawn's block (the resource tracker's has no SIGHUP)
    old = real_mask(how, signals)
    if sys.argv[1] == "as the window opens" and how == signal.SIG_BLOCK and signal.SIGHUP in signals:
        os.kill(os.getpid(), signal.SIGINT)
    return old
ctx.Process.start = start_with_ctrl_c
spawn.signal.pthread_sigmask = mask_then_ctrl_c
process = spawn.start(ctx, time.sleep, (0,), name="t", daemon=False)
process.join()
print(len(got), process.exitcode)
"""


@pytest.mark.parametrize("when", ["while starting", "as the window opens"])
def test_a_ctrl_c_while_a_process_starts_reaches_the_command_line(tmp_path, when):
    # robocon.spawn ignores Ctrl-C while it starts a process (so the process is born immune),
    # with it blocked, so that one pressed then waits instead. The first start also starts
    # multiprocessing's resource tracker, which unblocks SIGINT when it has: a Ctrl-C pressed
    # while starting then came in while ignored, and was lost (1 start in 3 of the test above).
    # One pending as the window opens would be discarded by the ignoring itself.
    done = subprocess.run([sys.executable, "-c", CTRL_C_WHILE_STARTING, when], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert (done.returncode, done.stdout, done.stderr) == (0, "1 0\n", "")


def test_ctrl_c_before_the_command_line_loads_and_after_it_is_done(tmp_path):
    # The two ends of a command, made certain: a Ctrl-C while robocon/__main__.py is loading the
    # command line is the one line and 130 at once (no KeyboardInterrupt for an import to turn
    # into a traceback); one once the command is done leaves its exit status as it was (Python
    # could otherwise die of it in its shutdown: status -2, nothing said).
    early = subprocess.run([sys.executable, "-c", (
        "import os, signal, time\n"
        "import robocon.__main__ as m\n"
        "m._ctrl_c_ends_at_once()\n"
        "os.kill(os.getpid(), signal.SIGINT)\n"
        "time.sleep(5)\n"
        "print('not reached')\n")], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert (early.returncode, early.stdout, early.stderr) == (130, "", "robocon: interrupted\n")
    done = subprocess.run([sys.executable, "-c", (
        "import os, signal, sys\n"
        "from robocon.__main__ import main\n"
        "sys.argv = ['robocon', '--version']\n"
        "try:\n"
        "    main()\n"
        "except SystemExit as exc:\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "    print('status', exc.code)\n"
        "    raise\n")], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.endswith("status 0\n") and done.stderr == "", done


def test_the_command_killed_still_finishes_the_file(tmp_path):
    # kill -9 of the command line: the recording process ends the match and finishes the file,
    # and nothing is printed after the command is gone.
    programs = fault_programs(tmp_path, "good", "slow")
    proc = start(["record", *programs, "-o", "m.mcap"], tmp_path)
    procs = recording_processes(proc.pid)
    wait_for_seconds(tmp_path, "m.mcap", 2)
    os.kill(proc.pid, signal.SIGKILL)
    out, err = proc.communicate(timeout=60)
    assert gone(*procs.values())
    s = summary(tmp_path / "m.mcap")
    assert s["status"] == "interrupted" and s["recorded_until"] >= 2
    assert [r["status"] for r in s["robots"]] == ["running", "running"]
    finished_whole(tmp_path / "m.mcap", "interrupted")
    the_good_robot_went_on(tmp_path / "m.mcap", s["recorded_until"])
    only_files(tmp_path, "m.mcap")


def test_the_command_killed_leaves_no_output_on_its_terminal(tmp_path):
    # The recording's processes share the command's stdout and stderr (here, files): after a
    # kill -9 of the command, nothing at all is written there.
    programs = fault_programs(tmp_path, "slow")
    with open(tmp_path / "out.txt", "w") as out, open(tmp_path / "err.txt", "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "robocon", "record", *programs, "-q", "-o", "m.mcap"],
                                cwd=tmp_path, stdout=out, stderr=err, start_new_session=True)
        procs = recording_processes(proc.pid)
        wait_for_seconds(tmp_path, "m.mcap", 2)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(60)
        assert gone(*procs.values())
    assert (tmp_path / "out.txt").read_text() == "" and (tmp_path / "err.txt").read_text() == ""
    assert summary(tmp_path / "m.mcap")["status"] == "interrupted"


def test_the_recording_process_killed_is_finished_by_the_command(tmp_path):
    programs = fault_programs(tmp_path, "good", "slow")
    proc = start(["record", *programs, "-q", "-o", "m.mcap"], tmp_path)
    procs = recording_processes(proc.pid)
    wait_for_seconds(tmp_path, "m.mcap", 2)
    os.kill(procs["recorder"], signal.SIGKILL)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert "the recording process was killed by signal 9" in err
    assert gone(procs["simulation"])
    s = summary(tmp_path / "m.mcap")
    assert s["status"] == "aborted" and s["recorded_until"] >= 2
    finished_whole(tmp_path / "m.mcap", "aborted")
    the_good_robot_went_on(tmp_path / "m.mcap", s["recorded_until"])
    only_files(tmp_path, "m.mcap")


# -- the file out of the robots' reach ------------------------------------------------------------------


def test_the_simulation_holds_no_descriptor_of_the_file(tmp_path):
    programs = fault_programs(tmp_path, "good", "descriptors")
    done = robocon(["record", *programs, "--duration", "4", "-o", "m.mcap"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert "[1   2.000] match file descriptors: []" in done.stdout
    assert summary(tmp_path / "m.mcap")["status"] == "complete"
    assert [line for line in done.stdout.splitlines() if "alive" in line][-1] == "[0   3.000] alive 3"


def test_a_second_recording_to_the_same_file_is_refused_and_the_first_goes_on(tmp_path):
    programs = fault_programs(tmp_path, "good", "slow")
    first = start(["record", *programs, "-q", "-o", "m.mcap"], tmp_path)
    wait_for_seconds(tmp_path, "m.mcap", 1)
    second = robocon(["record", *programs, "--duration", "5", "-q", "-o", "m.mcap"], tmp_path)
    assert second.returncode == 2
    assert said(second.stderr) == [
        "robocon: error: m.mcap: cannot record: m.mcap.partial exists: another recording to it is running, "
        "or one was killed and left it (it opens with robocon info or replay); remove it to record here"]
    assert second.stdout == ""
    at = read_match(tmp_path / "m.mcap.partial").recorded_until
    wait_for_seconds(tmp_path, "m.mcap", at + 2)       # the first goes on
    os.killpg(first.pid, signal.SIGINT)
    out, err = first.communicate(timeout=120)
    assert first.returncode == 130, err
    s = summary(tmp_path / "m.mcap")
    assert s["status"] == "interrupted" and s["recorded_until"] >= at + 2
    assert [r["program"] for r in s["robots"]] == ["good.py", "slow.py"]
    finished_whole(tmp_path / "m.mcap", "interrupted")
    the_good_robot_went_on(tmp_path / "m.mcap", s["recorded_until"])
    only_files(tmp_path, "m.mcap")


@pytest.mark.parametrize("planted", ["symlink", "folder"])
def test_a_planted_partial_is_refused_and_left_alone(tmp_path, planted):
    programs = fault_programs(tmp_path, "good")
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    if planted == "symlink":
        (tmp_path / "m.mcap.partial").symlink_to(target)
        what = "is a symbolic link (robocon never writes through one)"
    else:
        (tmp_path / "m.mcap.partial").mkdir()
        what = "is a folder"
    done = robocon(["record", *programs, "--duration", "2", "-q", "-o", "m.mcap"], tmp_path)
    assert done.returncode == 2
    assert said(done.stderr) == [f"robocon: error: m.mcap: cannot record: m.mcap.partial {what}"]
    assert target.read_text() == "keep me" and not (tmp_path / "m.mcap").exists()


def _tmpfs_available():
    try:
        return subprocess.run(["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=64k none /mnt"],
                              capture_output=True, timeout=20).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def _fill_the_disk(tmp_path, size_kb):
    """Record into a tiny file system of its own (a tmpfs in a private mount namespace), filled by
    a robot that prints lines that do not compress, beside tests/faults/good.py: (stderr, info of
    the file); the file is copied out as tmp_path/out.mcap."""
    fault_programs(tmp_path, "good")
    (tmp_path / "noisy.py").write_text("import random, time\nimport robot\nR = robot.Robot()\nwhile True:\n"
                                       "    print('%x' % random.getrandbits(8000))\n    time.sleep(0.02)\n")
    (tmp_path / "noisy.toml").write_text('duration = 120\n[[robots]]\nprogram = "good.py"\n'
                                         '[[robots]]\nprogram = "noisy.py"\n')
    disk = tmp_path / "disk"
    disk.mkdir()
    script = (f"mount -t tmpfs -o size={size_kb}k none {disk} && cd {disk} && "
              f"{sys.executable} -m robocon record --match ../noisy.toml -q -o m.mcap; echo status $?; "
              f"ls -A; {sys.executable} -m robocon info m.mcap --json; cp m.mcap ../out.mcap")
    done = subprocess.run(["unshare", "-rm", "bash", "-c", script], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300)
    lines = done.stdout.splitlines()
    at = lines.index("status 1")
    assert lines[at + 1:-1] == ["m.mcap"], lines           # no .partial, no staging or reserve file
    return done.stderr, json.loads(lines[-1])


DISK_FULL = ("robocon: aborted: the match file could not be written further (No space left on device); "
             "m.mcap holds the match up to then")


@pytest.mark.skipif(not _tmpfs_available(), reason="needs `unshare -rm` to mount a small tmpfs")
def test_disk_full_is_one_line_and_the_file_finished_as_far_as_written(tmp_path):
    # The recording keeps room in reserve beside its file: when the disk fills, the file is
    # finished up to its last whole second, marked aborted, saying why.
    err, s = _fill_the_disk(tmp_path, 2048)
    assert said(err) == [DISK_FULL]
    assert s["status"] == "aborted" and s["recorded_until"] >= 10
    assert s["abort"]["message"] == "the match file could not be written further (No space left on device)"
    finished_whole(tmp_path / "out.mcap", "aborted")
    the_good_robot_went_on(tmp_path / "out.mcap", s["recorded_until"])


@pytest.mark.skipif(not _tmpfs_available(), reason="needs `unshare -rm` to mount a small tmpfs")
def test_disk_full_without_room_in_reserve_still_leaves_one_file_that_opens(tmp_path):
    # A disk too small even for the reserve: the file is finished if it can be (in place), or
    # else kept cut at its last whole second, under its name, and the line says which.
    err, s = _fill_the_disk(tmp_path, 300)
    assert s["recorded_until"] >= 1 and s["complete"] is False
    unfinished = ("robocon: error: cannot write m.mcap: No space left on device; m.mcap holds the match up "
                  "to its last whole second, unfinished (no room to finish it)")
    assert said(err) == [DISK_FULL if s["status"] == "aborted" else unfinished]
    assert s["status"] in ("aborted", "truncated")


def test_garbage_from_the_simulation_is_refused_and_the_file_finished(tmp_path):
    # A program that reaches the simulation's connection (the engine is in its process) can end
    # the match, but not write into the file: the recording process checks every writer call.
    programs = fault_programs(tmp_path, "good", "forger")
    done = robocon(["record", *programs, "-q", "-o", "m.mcap"], tmp_path)
    assert done.returncode == 1, done.stderr
    assert done.stderr.startswith("robocon: aborted: the simulation process sent a malformed record (")
    s = summary(tmp_path / "m.mcap")
    assert s["status"] == "aborted" and s["recorded_until"] == 2.0
    finished_whole(tmp_path / "m.mcap", "aborted")
    the_good_robot_went_on(tmp_path / "m.mcap", 2)
    only_files(tmp_path, "m.mcap")


def test_a_forged_heartbeat_does_not_get_another_robot_blamed(tmp_path):
    # The heartbeat is shared memory in the robots' own process: a program that finds it (gc)
    # can say robot 0's turn is running, then block. The stack dump names its own file, which
    # is robot 1's program and not robot 0's, so robot 1 is blamed (robocon.watchdog.blamed_zone).
    stuck_robot_1(tmp_path, "blamer", 8, "waited over 1.5 s")


def test_with_untrusted_the_heartbeat_is_out_of_reach(tmp_path):
    # README "Trust": with --untrusted no program reaches the heartbeat, so it decides blame.
    programs = fault_programs(tmp_path, "good", "blamer")
    done = robocon(["record", *programs, "--duration", "3", "-q", "-o", "m.mcap", "--untrusted", "--json"],
                   tmp_path)
    assert done.returncode == 0, done.stderr
    robots = json.loads(done.stdout)["robots"]
    assert robots[1]["status"] == "crashed" and robots[1]["error"]["line"] == 2
    assert robots[1]["error"]["message"].startswith("import gc: refused with --untrusted")
    finished_whole(tmp_path / "m.mcap", "complete")
    the_good_robot_went_on(tmp_path / "m.mcap", 3)


def test_blame_follows_the_stack_where_it_contradicts_the_heartbeat():
    from robocon.watchdog import blamed_zone
    programs = {0: "good.py", 1: "bad.py", 2: "bots/main.py", 3: "bots/main.py"}
    assert blamed_zone(0, "bad.py", programs, untrusted=False) == 1      # forged: the stack's robot
    assert blamed_zone(None, "bad.py", programs, untrusted=False) == 1   # "between turns", forged
    assert blamed_zone(1, "bad.py", programs, untrusted=False) == 1
    assert blamed_zone(0, "helper.py", programs, untrusted=False) == 0   # no robot's program: the heartbeat
    assert blamed_zone(0, None, programs, untrusted=False) == 0
    assert blamed_zone(0, "bots/main.py", programs, untrusted=False) is None   # robot 2 or 3: nobody named
    assert blamed_zone(2, "bots/main.py", programs, untrusted=False) == 2
    assert blamed_zone(0, "bad.py", programs, untrusted=True) == 0       # nothing can write it then


CHANGED = ("robocon: warning: m.mcap.partial was changed by another program while it was recorded (a robot?); "
           "m.mcap is finished from robocon's own copy")


@pytest.mark.parametrize("attack", ["overwrite", "replace"])
def test_a_program_that_writes_the_file_by_its_path_changes_nothing(tmp_path, attack):
    # The simulation runs as the user who records, so a program can open NAME.partial by its
    # path (or the recording process's descriptor through /proc): the recording process keeps
    # its own copy of what it wrote and finishes the file from that, saying so.
    programs = fault_programs(tmp_path, "good", attack)
    done = robocon(["record", *programs, "--duration", "4", "-q", "-o", "m.mcap"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert said(done.stderr) == [CHANGED]
    log = finished_whole(tmp_path / "m.mcap", "complete")
    assert [line.text for line in log.logs if line.zone == 1] == [
        "wrote over the file" if attack == "overwrite" else "replaced the file"]
    the_good_robot_went_on(tmp_path / "m.mcap", 4)
    only_files(tmp_path, "m.mcap")
    # Re-simulated, the attack finds other files (the overwriter finds the re-simulation's, through
    # the recording process's descriptors, and that one too is finished from the copy), so it
    # runs differently from 2 s on; everything before is reproduced.
    again = robocon(["verify", "m.mcap"], tmp_path)
    assert again.returncode == 1, again.stdout + again.stderr
    lines = again.stdout.strip().splitlines()
    # Where verify confines the simulation (engine.confine: Landlock), the overwriter cannot open
    # the recording process's descriptors at all, so nothing is changed and nothing said.
    if attack == "overwrite" and not confine.available():
        assert lines.pop(0) == ("m.mcap: re-simulating: verify.mcap.partial was changed by another program while "
                                "it was recorded (a robot?); verify.mcap is finished from robocon's own copy")
    assert lines[0].startswith("m.mcap: DIFFERENT: the re-simulation first diverges in second 3 (2-3 s): "
                               "robot 1's output differs at line 1"), lines


def test_a_file_written_over_then_aborted_is_finished_from_the_copy(tmp_path):
    programs = fault_programs(tmp_path, "good", "overwrite")
    (tmp_path / "overwrite.py").write_text((tmp_path / "overwrite.py").read_text()
                                           + "time.sleep(0.5)\nimport ctypes\nctypes.string_at(0)\n")
    done = robocon(["record", *programs, "-q", "-o", "m.mcap"], tmp_path)
    assert done.returncode == 1, done.stderr
    assert said(done.stderr) == [
        CHANGED, "robocon: aborted: robot 1 crashed the simulation process (Segmentation fault) at overwrite.py:26; "
                 "m.mcap holds the match up to then"]
    finished_whole(tmp_path / "m.mcap", "aborted")
    the_good_robot_went_on(tmp_path / "m.mcap", 2)
    only_files(tmp_path, "m.mcap")


# -- the portable paths, on Linux ---------------------------------------------------------------------


def test_the_simulation_is_a_spawned_interpreter(tmp_path):
    # multiprocessing's spawn start method: a fresh interpreter, as on macOS and Windows.
    programs = fault_programs(tmp_path, "slow")
    proc = start(["record", *programs, "-q", "-o", "m.mcap"], tmp_path)
    try:
        procs = recording_processes(proc.pid)
        for pid in procs.values():
            cmdline = psutil.Process(pid).cmdline()
            assert "--multiprocessing-fork" in cmdline and any("spawn_main" in part for part in cmdline), cmdline
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        proc.communicate(timeout=120)
    assert proc.returncode == 130


def test_without_an_address_space_cap_the_memory_watch_names_the_hog(tmp_path):
    # What macOS and Windows get (no RLIMIT_AS there): the recording process watches the memory
    # the simulation really uses and ends the match when it goes over, naming the robot.
    programs = fault_programs(tmp_path, "good", "hog")
    env = dict(os.environ, ROBOCON_PORTABLE_ONLY="1")
    done = robocon(["record", *programs, "-q", "-o", "m.mcap", "--memory-limit", "200"], tmp_path, env=env)
    assert done.returncode == 1, done.stderr
    s = summary(tmp_path / "m.mcap")
    assert s["status"] == "aborted" and s["abort"]["zone"] == 1
    assert s["abort"]["message"].startswith("robot 1 went over the memory limit (200 MB)")
    assert s["abort"]["file"] in ("hog.py", None)
    assert s["abort"]["message"] in done.stderr
    finished_whole(tmp_path / "m.mcap", "aborted")
    the_good_robot_went_on(tmp_path / "m.mcap", s["recorded_until"])


@pytest.mark.parametrize("fault, how", [("burn", "ran over 1 s of CPU time"), ("block", "waited over 1 s")])
def test_without_stack_dump_signals_the_timer_names_the_stuck_line(tmp_path, fault, how):
    # What Windows gets (no SIGUSR1): faulthandler's timer, re-armed every simulated second,
    # dumps the stack of a second that lasts too long, and the backstop names that line.
    programs = fault_programs(tmp_path, "good", fault)
    env = dict(os.environ, ROBOCON_PORTABLE_ONLY="1")
    done = robocon(["record", *programs, "-q", "-o", "m.mcap", "--wall-limit", "1"], tmp_path, env=env)
    assert done.returncode == 1, done.stderr
    assert f"robot 1's turn {how} at {fault}.py:7 in one call that never returned" in done.stderr, done.stderr
