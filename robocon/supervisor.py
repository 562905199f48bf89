"""Runs a recording in a child process and makes sure its file is always finished.

The child (robocon.engine.worker) simulates and writes the match file. This side relays its
prints and progress, forwards Ctrl-C, and watches its heartbeat: a robot turn that runs longer
than the wall-clock limit (one C-level call that never returns) ends the recording there (SPEC 6,
the backstop): the child's stack is dumped to name the robot's file:line, the child is killed,
and the file is finished up to its last whole second and marked aborted. A child that dies any
other way (a crash in a C extension, the kernel's OOM killer) is handled the same way.
"""

from __future__ import annotations

import ctypes
import json
import mmap
import os
import re
import select
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

from robocon.engine.worker import HEARTBEAT_BYTES
from robocon.formats.errors import RoboconError
from robocon.formats.records import Abort, Recording, Result, Status

_FRAME = re.compile(r'^\s*File "([^"/][^"]*)", line (\d+)')


class RecordingFailed(RoboconError):
    """Nothing usable was recorded (the child died before its first simulated second)."""

    exit_status = 1


def record(match, output: str | Path, *, on_print=None, on_progress=None, wall_limit: float = 10.0,
           memory_limit: int | None = 2 * 1024**3, pace: float | None = None,
           on_interrupt: Callable[[], None] | None = None) -> Recording:
    """Record `match` into `output` in a supervised child process (see the module docstring)."""
    from robocon.engine.config import to_dict

    output = Path(output).absolute()
    partial = output.with_name(output.name + ".partial")
    with tempfile.TemporaryDirectory(prefix="robocon-") as tmp:
        hb_path, dump_path = Path(tmp) / "heartbeat", Path(tmp) / "stack"
        hb_path.write_bytes(bytes(HEARTBEAT_BYTES))
        read_fd, write_fd = os.pipe()
        job = {
            "config": to_dict(match), "base_dir": str(match.base_dir), "output": str(output),
            "wall_limit": wall_limit, "memory_limit": memory_limit, "prints": on_print is not None,
            "pace": pace, "msg_fd": write_fd, "heartbeat": str(hb_path), "dump": str(dump_path),
        }
        env = dict(os.environ, PYTHONHASHSEED="0")
        child = subprocess.Popen([sys.executable, "-P", "-m", "robocon.engine.worker"], stdin=subprocess.PIPE,
                                 stdout=subprocess.DEVNULL, pass_fds=(write_fd,), env=env)
        os.close(write_fd)
        interrupts = []

        def on_sigint(signum, frame):
            interrupts.append(time.monotonic())
            if on_interrupt is not None:
                on_interrupt()
            if child.poll() is None:
                child.send_signal(signal.SIGINT)

        previous = signal.signal(signal.SIGINT, on_sigint)
        try:
            child.stdin.write(json.dumps(job).encode())
            child.stdin.close()
            with open(hb_path, "r+b") as hb_file:
                hb_map = mmap.mmap(hb_file.fileno(), HEARTBEAT_BYTES)
                heartbeat = (ctypes.c_int64 * 2).from_buffer(hb_map)
                try:
                    done, stuck = _relay(child, read_fd, heartbeat, wall_limit, interrupts, on_print, on_progress)
                finally:
                    del heartbeat
                    hb_map.close()
        finally:
            signal.signal(signal.SIGINT, previous)
            os.close(read_fd)
            if child.poll() is None:
                child.kill()
            child.wait()

        if done is not None:
            return Recording(Path(done["path"]), Result.from_json(done["result"]))

        from robocon.formats.reader import MatchFileError
        from robocon.formats.repair import finish_partial

        if stuck is not None:
            zone, seconds = stuck
            file, line = _stuck_frame(dump_path)
            where = f" at {file}:{line}" if file else ""
            message = (f"robot {zone}'s turn ran over {seconds:.0f} s of real time{where} in one call that "
                       f"never returned (the wall-clock limit is {wall_limit:g} s)")
            status, abort = Status.ABORTED, Abort(zone, file, line, message)
        elif interrupts:
            status, abort = Status.INTERRUPTED, None
        else:
            code = child.returncode
            how = f"was killed by signal {-code}" if code < 0 else f"exited with status {code}"
            status, abort = Status.ABORTED, Abort(None, None, None, f"the simulation process {how}")
        try:
            return finish_partial(partial, output, status, abort)
        except (MatchFileError, OSError) as exc:
            why = abort.message if abort is not None else status
            raise RecordingFailed(f"{why}; nothing was recorded ({exc})") from None


def _relay(child, read_fd, heartbeat, wall_limit, interrupts, on_print, on_progress):
    """Pass messages on until the child is done; returns (done message, stuck (zone, s) or None)."""
    buffer = b""
    done = None
    last_count, since = -1, time.monotonic()

    def deliver(lines):
        nonlocal done
        for raw in lines:
            if not raw.strip():
                continue
            message = json.loads(raw)
            if "prints" in message and on_print is not None:
                on_print([tuple(item) for item in message["prints"]])
            elif "progress" in message and on_progress is not None:
                on_progress(*message["progress"])
            elif "done" in message:
                done = message["done"]

    while True:
        ready, _, _ = select.select([read_fd], [], [], 0.2)
        if ready:
            chunk = os.read(read_fd, 1 << 16)
            if not chunk:
                child.wait()
                return done, None
            buffer += chunk
            *lines, buffer = buffer.split(b"\n")
            deliver(lines)
        now = time.monotonic()
        count, zone = heartbeat[0], heartbeat[1]
        if count != last_count or zone == 0:
            last_count, since = count, now
        elif now - since > wall_limit:
            child.send_signal(signal.SIGUSR1)
            time.sleep(0.5)
            child.kill()
            child.wait()
            return None, (zone - 1, now - since)
        if interrupts and now - interrupts[0] > 10 and child.poll() is None:
            # The child did not stop within 10 s of Ctrl-C (stuck in one call): end it here.
            child.kill()
        if child.poll() is not None and not ready:
            # Drain whatever is left, then stop.
            while chunk := os.read(read_fd, 1 << 16):
                buffer += chunk
            deliver(buffer.split(b"\n"))
            return done, None


def _stuck_frame(dump_path: Path):
    """The innermost frame of robot code (relative path) in the child's stack dump."""
    try:
        text = dump_path.read_text(errors="replace")
    except OSError:
        return None, None
    for line in text.splitlines():
        match = _FRAME.match(line)
        if match:
            return match.group(1), int(match.group(2))
    return None, None
