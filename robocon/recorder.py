"""The recording process: the trusted side of a recording, which owns its match file.

robocon.supervisor starts it for the command line (robocon.spawn), and it starts the simulation
process (engine.child), where the robots run. It creates NAME.partial exclusively, writes into it
the writer calls the simulation streams (formats.stream: struct and JSON, checked, never
unpickled), and finishes the file however the recording ends:

- complete, or interrupted (Ctrl-C, or the command line gone: hung up, killed, even `kill -9`):
  the simulation ends the match itself at the next step and its result is written;
- aborted: a robot's turn over the limit (robocon.watchdog: CPU time, or blocked in one call),
  the simulation over the memory cap, a hard crash (a segfault or abort in a robot's turn, named
  from faulthandler's dump), the simulation process dying or sending garbage: the file is
  finished up to its last whole simulated second (formats.repair);
- the disk full: the file is cut back to its last whole second and finished if there is room.

The simulation runs as the same user, so a robot can still open NAME.partial by its path (or
through /proc): the recording process keeps its own copy of every byte it writes (`Copy`), and
finishes the file from that copy, saying so, if what is on disk is not what it wrote. A match
file is a few MB (the demo's is 2 MB), so the copy costs that much memory here.

Messages with the command line (pickled: both ends are trusted, the simulation reaches neither):
in ("job", dict), ("stop",), ("kill",), None (no more jobs); out ("started", pid, create time),
("prints", lines), ("progress", done, total), ("warning", text), ("done", path, result JSON),
("refused", text):
bad output (exit 2), ("failed", text): nothing usable recorded (exit 1). One recording process
can run several jobs, reusing its simulation process while that stays healthy.
"""

from __future__ import annotations

import errno
import json
import os
import secrets
import selectors
import signal
import tempfile
import time
from multiprocessing import get_context
from multiprocessing.connection import wait
from pathlib import Path

from robocon import spawn
from robocon.engine import child as sim
from robocon.engine.memory import RESERVE
from robocon.formats.records import Abort, Result, Status
from robocon.formats.stream import StreamError, StreamReplay
from robocon.formats.partial import create_partial, mcap_writer, partial_path, publish
from robocon.watchdog import POLL, Probe, TurnWatch, blamed_zone, dumps, fatal_dump, robot_frame

DUMP_BYTES = 4 << 20        # the dump file is emptied past this size (between two turns)
MAX_FRAME = 1 << 30         # bytes in one frame from the simulation (a frame is ~1 MB; one record may be big)
RESERVE_BYTES = 512 << 10  # disk kept free beside the file, to finish it should the disk fill up
STOP_GRACE = 10.0           # seconds the simulation has to end the match after a stop, before it is killed
_FRAME_SLICE = 0.05         # seconds of frames handled before the next look at the child and the command
_SELECTABLE = os.name == "posix"    # connections and sentinels can be selected (not Windows' pipes)


class SimProcess:
    """The simulation process and what is shared with it: its connection, heartbeat and dump file."""

    def __init__(self, ctx, folder: Path):
        self.heartbeat = ctx.RawArray("q", sim.HEARTBEAT_SLOTS)
        self.dump_path = folder / f"stack-{time.monotonic_ns()}"
        self.dump_path.touch()
        self.conn, there = ctx.Pipe(duplex=True)
        self.process = spawn.start(ctx, sim.main, (there, self.heartbeat, str(self.dump_path)),
                                   name="robocon-simulation", daemon=True)
        there.close()
        self.probe = Probe(self.process.pid)
        self.healthy = True
        self.on_signal = sim.dumps_on_signal()      # how to get its stack (engine.child)

    def dump_text(self, start: int = 0) -> str:
        try:
            with open(self.dump_path, "rb") as file:
                file.seek(start)
                return file.read().decode("utf-8", "replace")
        except OSError:
            return ""

    def dump_size(self) -> int:
        try:
            return os.stat(self.dump_path).st_size
        except OSError:
            return 0

    def truncate_dumps(self) -> None:
        """Empty the dump file (the child appends, so it writes on from the start)."""
        try:
            os.truncate(self.dump_path, 0)
        except OSError:
            pass

    def stack_frame(self, since: int, wait: float, timeout: float) -> tuple[str | None, int | None]:
        """The robot's file:line from a stack dump of the child, taken while it is stuck: asked
        for now (SIGUSR1), or else the timer's latest since offset `since` of the dump file,
        waiting up to `timeout` for one. (None, None) if there is none."""
        deadline = time.monotonic() + (wait if self.on_signal else timeout)
        if self.on_signal:
            self.truncate_dumps()
            since = 0
            try:
                os.kill(self.process.pid, signal.SIGUSR1)
            except OSError:
                return None, None
        while True:
            # On a signal the file holds just that dump (headed "Current thread ..."); the
            # timer's dumps are headed "Timeout (...)!", the last is the latest.
            text = self.dump_text(since)
            found = [text] if self.on_signal and "File " in text else dumps(text)
            if found:
                time.sleep(0.05)     # faulthandler writes a dump in microseconds: it is whole now
                text = self.dump_text(since)
                return robot_frame(text if self.on_signal else dumps(text)[-1])
            if time.monotonic() >= deadline:
                return None, None
            time.sleep(0.05)

    def kill(self) -> None:
        self.healthy = False
        if self.process.is_alive():
            self.process.kill()
        self.process.join()

    def close(self) -> None:
        try:
            if self.healthy and self.process.is_alive():
                self.conn.send(None)
                self.process.join(5)
        except OSError:
            pass
        self.kill()
        self.conn.close()
        try:
            self.dump_path.unlink()
        except OSError:
            pass


def main(cli) -> None:
    """Serve recording jobs from the command line's connection `cli` (the spawned target)."""
    sim.quiet()
    stopping = []
    if hasattr(signal, "SIGTERM"):
        signal.signal(signal.SIGTERM, lambda *_: stopping.append(True))
    os.environ["PYTHONHASHSEED"] = "0"    # the simulation runs under a fixed hash seed (SPEC 6)
    ctx = get_context("spawn")
    with tempfile.TemporaryDirectory(prefix="robocon-") as tmp:
        child = None
        try:
            child = SimProcess(ctx, Path(tmp))   # started at once: its imports overlap ours
            while True:
                try:
                    message = cli.recv()
                except (EOFError, OSError):
                    return
                if message is None:
                    return
                if message[0] != "job":
                    continue        # a late ("stop",) after a job ended
                if not child.healthy:
                    child.close()
                    child = SimProcess(ctx, Path(tmp))
                if not Job(cli, child, message[1], stopping).run():
                    return          # the command line is gone
        finally:
            if child is not None:
                child.close()


class Copy:
    """The match file as the recording process writes it, with a copy of every byte kept here:
    what the mcap Writer writes into (write, tell, flush)."""

    def __init__(self, file):
        self.file = file
        self.data = bytearray()

    def write(self, data) -> int:
        self.file.write(data)
        self.data += data
        return len(data)

    def tell(self) -> int:
        return len(self.data)

    def flush(self) -> None:
        self.file.flush()

    def intact(self, path: Path) -> bool:
        """Whether `path` is still this file and holds exactly the bytes written (call after
        flush)."""
        fd = self.file.fileno()
        try:
            there, written = os.lstat(path), os.fstat(fd)
        except OSError:
            return False
        if (there.st_dev, there.st_ino) != (written.st_dev, written.st_ino) or written.st_size != len(self.data):
            return False
        view, at = memoryview(self.data), 0
        while at < len(view):
            got = os.pread(fd, min(len(view) - at, 1 << 24), at)
            if not got or got != view[at:at + len(got)]:
                return False
            at += len(got)
        return True


class Job:
    """One recording: the file, the stream into it, the watch over the child, the ending."""

    def __init__(self, cli, child: SimProcess, job: dict, stopping: list):
        self.cli, self.child, self.job, self.stopping = cli, child, job, stopping
        self.output = Path(job["output"])
        self.partial = partial_path(self.output)
        self.limit = float(job["wall_limit"])
        # The child's stack-dump timer (where there is no SIGUSR1) fires only in a simulated
        # second longer than any that is not stuck: over the limit, and over a paced second.
        self.dump_after = job["dump_after"] = self.limit + 1 + (1 / job["pace"] if job.get("pace") else 0)
        self.file = None
        self.copy: Copy | None = None   # the file's bytes as written here (see the module docstring)
        self.replay = None
        self.good_size = 0          # bytes of the file that end at a whole simulated second
        self.result: Result | None = None
        self.finished = False       # the stream's finish() was replayed
        self.stop_at = None         # when a stop was asked for
        self.failure: Abort | None = None    # why the child was killed (stuck, memory, garbage)
        self.engine_error = None
        self.disk_error: OSError | None = None
        self.memory_limit = None
        self.reserve = None         # a hidden file holding RESERVE_BYTES of the disk
        self.turn = None            # (turns, zone + 1) last seen, and the dump file's size then:
        self.turn_dumps_from = 0    # the dumps written since are of that turn

    # -- talking to the command line ---------------------------------------------------------------

    def tell(self, *message) -> None:
        if self.cli is None:
            return
        try:
            self.cli.send(message)
        except (OSError, ValueError):
            self._cli_gone()

    def _cli_gone(self) -> None:
        self.cli = None
        self._stop()

    def _stop(self) -> None:
        if self.stop_at is None:
            self.stop_at = time.monotonic()
            self.child.heartbeat[sim.STOP] = 1

    # -- the job ---------------------------------------------------------------------------------------

    def run(self) -> bool:
        """Record the job; False if the command line went away meanwhile."""
        try:
            self.file = create_partial(self.partial)
        except OSError as exc:
            self.tell("refused", refusal(self.output, self.partial, exc))
            return self.cli is not None
        self.reserve = _reserve(self.output.parent, RESERVE_BYTES)
        try:
            self.copy = Copy(self.file)
            self.replay = StreamReplay(mcap_writer(self.copy))
            hb = self.child.heartbeat
            hb[sim.TURNS] = hb[sim.ZONE] = hb[sim.STOP] = 0
            # The child is told only the file's name: it never opens the file.
            self.child.conn.send({**self.job, "output": self.output.name})
            self.tell("started", self.child.process.pid, self.child.probe.created)
            self._follow()
        except BaseException as exc:   # noqa: BLE001 - whatever happens here, the file is finished
            if self.failure is None and self.disk_error is None:
                self.failure = Abort(None, None, None, f"the recording process failed: {type(exc).__name__}: {exc}")
        self._end()
        return self.cli is not None

    def _follow(self) -> None:
        """Relay and write until the child is done, dies, or is ended by the watch."""
        child = self.child
        watch = TurnWatch(self.limit)
        next_look = 0.0
        listening = self.cli
        with _Waiting(child.conn, child.process.sentinel, listening) as waiting:
            while True:
                if listening is not None and self.cli is None:     # the command line is gone
                    waiting.drop(listening)
                    listening = None
                ready = waiting.ready(POLL)
                if child.conn in ready:
                    if self._frames(waiting):
                        return
                elif child.process.sentinel in ready:
                    self._frames(waiting)   # whatever it sent before it died
                    child.healthy = False
                    return
                if self.cli is not None and self.cli in ready:
                    self._control()
                if self.stopping:
                    self._stop()
                now = time.monotonic()
                if now >= next_look:
                    next_look = now + POLL
                    if self._look(watch, now):
                        return
                if self.stop_at is not None and now - self.stop_at > max(STOP_GRACE, self.limit + 2):
                    child.kill()            # stuck past the grace: what it sent is all there is
                    return

    def _control(self) -> None:
        try:
            message = self.cli.recv()
        except (EOFError, OSError):
            self._cli_gone()
            return
        if message == ("stop",):
            self._stop()
        elif message == ("kill",):
            self._stop()
            self.child.kill()

    def _look(self, watch: TurnWatch, now: float) -> bool:
        """Check the turn in progress and the memory; True if the child was ended here."""
        sample = self.child.probe.sample()
        if sample is None:
            return False
        if self.memory_limit is None and self.good_size and self.job.get("memory_limit"):
            # What the simulator itself uses, once it has loaded and written its first second,
            # plus the robots' limit and the simulator's own reserve (engine/memory.py).
            self.memory_limit = sample.rss + int(self.job["memory_limit"]) + RESERVE
        hb = self.child.heartbeat
        turn = (hb[sim.TURNS], hb[sim.ZONE])
        if turn != self.turn:
            self.turn, self.turn_dumps_from = turn, self.child.dump_size()
        stuck = watch.observe(now, turn[0], turn[1], sample)
        if stuck is not None:
            file, line = self.child.stack_frame(self.turn_dumps_from, 2.0, self.dump_after + 1)
            where = f" at {file}:{line}" if file else ""
            stuck = stuck.blaming(self._blame(stuck.zone, file))
            self.failure = Abort(stuck.zone, file, line, stuck.describe(where, self.limit))
        elif self.memory_limit is not None and sample.rss > self.memory_limit:
            # It may be allocating fast: its stack at once (if it can be asked for), then the end.
            zone = turn[1] - 1 if turn[1] else None
            file, line = (None, None)
            if zone is not None:
                file, line = self.child.stack_frame(self.turn_dumps_from, 0.5, 0.0)
                zone = self._blame(zone, file)
            self.child.kill()
            where = f" at {file}:{line}" if file else ""
            who = f"robot {zone}" if zone is not None else "the simulation"
            mb = int(self.job["memory_limit"]) >> 20
            self.failure = Abort(zone, file, line, f"{who} went over the memory limit ({mb} MB){where}")
            return True
        else:
            if self.turn_dumps_from > DUMP_BYTES:
                self.child.truncate_dumps()
                self.turn_dumps_from = 0
            return False
        self.child.kill()
        return True

    def _blame(self, zone: int | None, file: str | None) -> int | None:
        """The robot to name: the heartbeat's `zone`, unless the stack at `file` says otherwise
        (robocon.watchdog.blamed_zone)."""
        config = self.job["config"]
        programs = {robot["zone"]: robot["program"] for robot in config["robots"]}
        return blamed_zone(zone, file, programs, bool(config.get("untrusted")))

    def _frames(self, waiting: _Waiting) -> bool:
        """Handle the frames waiting on the child's connection; True once the child is done
        with this job (or gone)."""
        conn = self.child.conn
        until = time.monotonic() + _FRAME_SLICE
        while True:
            try:
                frame = conn.recv_bytes(MAX_FRAME)
            except (EOFError, OSError):
                self.child.healthy = False
                return True
            if self._frame(frame):
                return True
            if time.monotonic() > until or conn not in waiting.ready(0):
                return False

    def _frame(self, frame: bytes) -> bool:
        kind, body = frame[:1], frame[1:]
        try:
            if kind == b"W":
                try:
                    calls = self.replay.feed(body)
                except OSError as exc:
                    self.disk_error = exc
                    self.child.kill()
                    return True
                if "flush" in calls:
                    self.good_size = self.copy.tell()
                if "finish" in calls:
                    self.finished = True
            elif kind == b"P":
                self.tell("prints", _lines(json.loads(body)))
            elif kind == b"G":
                done, total = json.loads(body)
                self.tell("progress", float(done), float(total))
            elif kind == b"D":
                self.result = Result.from_json(json.loads(body))
                return True
            elif kind == b"E":
                error = json.loads(body)
                self.engine_error = f"{error['type']}: {error['message']}"
                self.child.kill()       # what is left of a failed match is not worth reusing
                return True
            else:
                raise StreamError(f"an unknown frame {kind!r}")
        except (StreamError, ValueError, TypeError, KeyError) as exc:
            self.failure = Abort(None, None, None, f"the simulation process sent a malformed record ({exc})")
            self.child.kill()
            return True
        return False

    # -- the ending ------------------------------------------------------------------------------------

    def _end(self) -> None:
        if self.reserve is not None:
            self.reserve.close()    # its room is the room to finish the file in
            self.reserve = None
        if self.disk_error is None and self.finished and self.result is not None and self.failure is None:
            try:
                path = self._publish()
            except OSError as exc:
                self.disk_error = exc
            else:
                self.tell("done", str(path), self.result.to_json())
                return
        changed = False
        if self.disk_error is None and self.copy is not None:
            try:
                changed = not self._intact()
            except OSError:
                pass        # the disk's trouble, not another program's: finished from the copy anyway
        self._close_file()
        if self.disk_error is not None:
            self._after_disk_error()
            return
        if changed:
            self._warn_changed()
        status, abort = self._why()
        from robocon.formats.reader import MatchFileError
        from robocon.formats.repair import finish_partial

        try:
            done = finish_partial(self.partial, self.output, status, abort,
                                  data=bytes(self.copy.data) if self.copy is not None else None)
        except (MatchFileError, OSError) as exc:
            if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
                self.disk_error = exc
                self._after_disk_error()
                return
            _unlink(self.partial)
            why = abort.message if abort is not None else status
            self.tell("failed", f"{why}; nothing was recorded ({exc})")
            return
        self.tell("done", str(done.path), done.result.to_json())

    def _intact(self) -> bool:
        """Whether NAME.partial holds what was written (OSError: it cannot even be flushed)."""
        self.file.flush()
        return self.copy.intact(self.partial)

    def _publish(self) -> Path:
        """Make the finished file the match file; if what is on disk is not what was written
        (another program wrote into it, replaced or removed it), write it afresh from the copy."""
        if self._intact():
            return publish(self.file, self.partial, self.output)
        self._warn_changed()
        self._close_file()
        staging = self.output.with_name(f"{self.output.name}.{secrets.token_hex(4)}.finishing")
        file = create_partial(staging)
        try:
            with file:
                file.write(self.copy.data)
                publish(file, staging, self.output)
        except BaseException:
            _unlink(staging)
            raise
        _unlink(self.partial)
        return self.output

    def _warn_changed(self) -> None:
        self.tell("warning", f"{self.partial.name} was changed by another program while it was recorded "
                             f"(a robot?); {self.output.name} is finished from robocon's own copy")

    def _close_file(self) -> None:
        if self.file is not None and not self.file.closed:
            try:
                self.file.close()
            except OSError:
                pass

    def _why(self) -> tuple[Status, Abort | None]:
        """How a recording that the child did not finish ended."""
        if self.failure is not None:
            return Status.ABORTED, self.failure
        if self.engine_error is not None:
            return Status.ABORTED, Abort(None, None, None, f"the simulator failed: {self.engine_error}")
        process = self.child.process
        if not self.child.healthy:
            process.join(1)
            self.child.kill()
        fatal = fatal_dump(self.child.dump_text())
        if fatal is not None:
            reason, dump = fatal
            zone = self.child.heartbeat[sim.ZONE] - 1
            file, line = robot_frame(dump)
            where = f" at {file}:{line}" if file else ""
            zone = self._blame(zone if zone >= 0 else None, file)
            if zone is not None:
                return Status.ABORTED, Abort(zone, file, line,
                                             f"robot {zone} crashed the simulation process ({reason}){where}")
            return Status.ABORTED, Abort(None, file, line, f"the simulation process crashed ({reason}){where}")
        if self.stop_at is not None:
            return Status.INTERRUPTED, None
        code = process.exitcode
        if code is None:
            how = "stopped answering"
        elif code < 0:
            how = f"was killed by signal {-code}"
        else:
            how = f"exited with status {code}"
        return Status.ABORTED, Abort(None, None, None, f"the simulation process {how}")

    def _after_disk_error(self) -> None:
        """The file could not be written (the disk full): finish it as far as it was written."""
        from robocon.formats.repair import finish_cut

        exc = self.disk_error
        reason = exc.strerror or str(exc)
        if not self.good_size:
            _unlink(self.partial)
            self.tell("failed", f"cannot write {self.output.name}: {reason}; nothing was recorded")
            return
        abort = Abort(None, None, None, f"the match file could not be written further ({reason})")
        try:
            done = finish_cut(self.partial, self.output, self.good_size, Status.ABORTED, abort,
                              data=bytes(self.copy.data) if self.copy is not None else None)
        except OSError:
            kept = self.partial
            if not self.output.exists():
                try:
                    os.replace(self.partial, self.output)
                    kept = self.output
                except OSError:
                    pass
            self.tell("failed", f"cannot write {self.output.name}: {reason}; {kept.name} holds the match up to "
                                f"its last whole second, unfinished (no room to finish it)")
            return
        self.tell("done", str(done.path), done.result.to_json())


class _Waiting:
    """What a job waits on: the child's connection and sentinel, and the command line's
    connection while there is one. On POSIX one selector serves the whole job (a
    multiprocessing.connection.wait, or a Connection.poll, builds one each call: twice per
    simulated second); where pipes cannot be selected (Windows) ready() is wait()."""

    def __init__(self, *objects):
        self._objects = [o for o in objects if o is not None]
        self._selector = selectors.DefaultSelector() if _SELECTABLE else None
        if self._selector is not None:
            for o in self._objects:
                self._selector.register(o, selectors.EVENT_READ)

    def __enter__(self) -> _Waiting:
        return self

    def __exit__(self, *exc) -> None:
        if self._selector is not None:
            self._selector.close()

    def drop(self, obj) -> None:
        """Wait on `obj` no more."""
        self._objects.remove(obj)
        if self._selector is not None:
            self._selector.unregister(obj)

    def ready(self, timeout: float) -> list:
        """Those ready to be read, waiting up to `timeout` seconds for one."""
        if self._selector is None:
            return wait(self._objects, timeout)
        return [key.fileobj for key, _ in self._selector.select(timeout)]


def refusal(output: Path, partial: Path, exc: OSError) -> str:
    """The one line saying why `output` cannot be recorded: `partial` could not be created."""
    if isinstance(exc, FileExistsError):
        if partial.is_symlink():
            what = "is a symbolic link (robocon never writes through one)"
        elif partial.is_dir():
            what = "is a folder"
        else:
            what = ("exists: another recording to it is running, or one was killed and left it "
                    "(it opens with robocon info or replay); remove it to record here")
        return f"{output.name}: cannot record: {partial.name} {what}"
    return f"{output.name}: cannot record: {partial.name}: {exc.strerror or exc}"


def _reserve(folder: Path, size: int):
    """A file in `folder` holding `size` bytes of its disk, gone (and the room free again) once
    closed or when this process ends, however it ends; None if there is no room for it."""
    try:
        reserve = tempfile.TemporaryFile(dir=folder, prefix=".robocon-reserve-")
    except OSError:
        return None
    try:
        chunk = os.urandom(64 << 10)    # not zeros: a compressing file system would not hold room for them
        for _ in range(size // len(chunk)):
            reserve.write(chunk)
        reserve.flush()
        os.fsync(reserve.fileno())
    except OSError:
        reserve.close()
        return None
    return reserve


def _lines(value) -> list:
    """Printed lines as the child sent them, checked: (t_ns, zone, stream, text)."""
    if not isinstance(value, list):
        raise ValueError("prints are not a list")
    lines = []
    for item in value:
        if not (isinstance(item, list) and len(item) == 4 and isinstance(item[0], int) and isinstance(item[1], int)
                and isinstance(item[2], str) and isinstance(item[3], str)):
            raise ValueError("a malformed printed line")
        lines.append(tuple(item))
    return lines


def _unlink(path: Path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass
