"""Robot programs as greenlets, scheduled in simulated time.

Each robot has its own clock in integer nanoseconds. The engine advances the world in physics
steps; before each step it gives every live robot, in zone order, a turn that lasts until the
robot's clock reaches the end of that step (its "deadline"). Running code charges the clock
(the CPU costs of SPEC 5), so a robot's clock never runs more than one step ahead of the world,
busy-waits end, and `while True: pass` only burns its own robot's time.
"""

from __future__ import annotations

import contextlib
import random
import sys
import time
from dataclasses import dataclass

from greenlet import GreenletExit, getcurrent

from robocon.engine.memory import MemoryShares
from robocon.formats.records import EventKind, RobotStatus, Stream
from robocon.formats.units import EVENT_CAP, NS
from robocon.robot.context import ContextGreenlet

# Bound before any patching. The backstop counts the CPU time a turn took, not the wall clock: a
# recording that was suspended (Ctrl-Z) or waited for a busy machine's CPU blames no robot.
_cpu = time.thread_time

# The interpreter's settings a program may make for itself (patches.py keeps what each robot
# set in its context's `interpreter`): name -> (read, write), bound before any patching.
INTERPRETER_SETTINGS = {
    "recursionlimit": (sys.getrecursionlimit, sys.setrecursionlimit),
    "int_max_str_digits": (sys.get_int_max_str_digits, sys.set_int_max_str_digits),
}

MAX_LINE = 10_000   # characters of a printed line kept in one log line
CUT = f" [robocon: line cut at {MAX_LINE} characters]"
LINE_CAP, BYTE_CAP = 1_000_000, 50_000_000   # per robot; past either, lines are counted, not kept
# Events a robot's own code causes are capped at EVENT_CAP a simulated second (as the reader
# budgets a file); these, once each per robot, are always recorded.
_UNCAPPED = frozenset({EventKind.STARTED, EventKind.FINISHED, EventKind.CRASHED, EventKind.DROPPED,
                       EventKind.EVENTS_DROPPED})


@dataclass(frozen=True)
class Costs:
    """CPU costs in integer simulated nanoseconds (the config gives microseconds)."""

    loop: int
    clock: int
    print: int
    api: int
    sleep: int

    @classmethod
    def from_microseconds(cls, loop, clock, print, api, sleep):
        return cls(*(round(v * 1000) for v in (loop, clock, print, api, sleep)))


FREE = Costs(0, 0, 0, 0, 0)


class ProgramExit(BaseException):
    """os._exit() in a robot program: that program ends at once (its process would), nothing else."""

    def __init__(self, code):
        super().__init__(code)
        self.code = code


class Backstop(Exception):
    """A robot's turn took more CPU time than the limit; the recording must end here."""

    def __init__(self, zone, file, line, seconds):
        self.zone, self.file, self.line, self.seconds = zone, file, line, seconds
        where = f" at {file}:{line}" if file else ""
        super().__init__(f"robot {zone}'s turn ran {seconds:.1f} s of CPU time{where} without yielding")


class RobotContext:
    """Everything one robot's program can reach: its clock, actuators, streams and output. The
    robot module sees it through the robocon.robot.context.RobotContext protocol."""

    def __init__(self, zone, program, config, mode, costs: Costs, rng: random.Random, noise, sink,
                 numpy_seed=(0,)):
        self.zone = zone
        self.program = program
        self.config = config
        self.mode = mode
        self.costs = costs
        self.random = rng
        self.noise = noise
        self.numpy_seed = list(numpy_seed)  # entropy of this robot's numpy.random streams
        self.numpy_state = None      # numpy.random's global functions, for this robot (made on use)
        self.numpy_generators = 0    # unseeded default_rng() calls so far
        self.sink = sink
        self.clock = 0
        self.deadline = 0
        self.killed = False
        self.exiting = None          # exit code once the program called os._exit()
        self.done = False
        self.has_robot = False
        self.motors = [0.0, 0.0]     # the power each wheel's motor is set to, percent
        self.servos = [0, 0, 0, 0]
        self.status = RobotStatus.RUNNING
        self.exit_code = None
        self.error = None
        self.files = set()
        self.in_print = False
        self._partial = {Stream.STDOUT: "", Stream.STDERR: ""}
        self.line_cap, self.byte_cap = LINE_CAP, BYTE_CAP
        self.lines_kept = self.bytes_kept = self.lines_dropped = 0
        self.event_cap = EVENT_CAP
        self.events_second = 0       # the simulated second the counts below are of
        self.events_kept = self.events_dropped = 0
        self.events_uncapped = False  # while the engine itself stops the motors at the program's end
        self.parent = None
        self.greenlet = None
        self.asyncio = (None, None)  # its asyncio running loop and event loop policy (see _thread_state)
        self.camera = None           # camera(res, t_ns, **library) -> (markers, times, latency_ns)
        self.motor_power = True      # the 12 V rail: off after R.stop(), for the rest of the match
        self.power_cut_at = None     # (file, line) of the R.stop() that cut it
        self.warned = set()          # the keys of the warnings given once
        self.process = None          # what its program sees of its process (engine.process.ProcessView)
        self.memory = MemoryShares(None, ())   # the match's memory account (engine/memory.py); none by default
        self.untrusted = False       # its code held to engine/untrusted.py (record --untrusted)
        self.guard = None            # then its engine.untrusted.Guard (made by the sandbox)
        self.interpreter = {}        # the INTERPRETER_SETTINGS its program set: in force in its turns

    # -- time ------------------------------------------------------------------------------
    def charge(self, ns):
        """Spend `ns` of this robot's time; hand over to the scheduler when its turn is up."""
        self.clock += ns
        if self.clock >= self.deadline:
            self.pause()

    def pause(self):
        """Return to the scheduler until the world catches up with this robot's clock."""
        if not self.killed:
            memory = self.memory
            memory.leave(self)
            try:
                self.parent.switch()
            finally:
                if self.interpreter:
                    _set_interpreter(self.interpreter)
            memory.enter(self)
        if self.killed:
            raise GreenletExit

    def check(self):
        """Raised into `except` handlers: a program may not swallow the end of the match, nor
        its own os._exit()."""
        if self.killed:
            raise GreenletExit
        if self.exiting is not None:
            raise ProgramExit(self.exiting)

    def read_clock(self):
        """The time now (ns), then charge the cost of reading a clock."""
        now = self.clock
        self.charge(self.costs.clock)
        return now

    def sleep(self, seconds):
        if seconds < 0:
            raise ValueError("sleep length must be non-negative")
        self.charge(max(round(seconds * NS), self.costs.sleep))

    def api(self):
        self.charge(self.costs.api)

    @contextlib.contextmanager
    def free(self):
        """Run the simulator's own work in this robot (loading its copies of library modules)
        without charging CPU costs: the program's code is what costs time."""
        costs, self.costs = self.costs, FREE
        try:
            yield
        finally:
            self.costs = costs

    def see(self, res, **library):
        """Capture now; return after the camera's latency (simulated time passes meanwhile).
        `library`: how the robot's library turns the picture into markers (see vision.capture)."""
        markers, times, latency_ns = self.camera(res, self.clock, **library)
        self.charge(latency_ns)
        return markers, times

    # -- actuators and events --------------------------------------------------------------
    def claim_robot(self):
        if self.has_robot:
            raise RuntimeError("Robot() was already created: a program creates one Robot and keeps it")
        self.has_robot = True

    def set_motor(self, index, value):
        """Motor `index` (1 left, 2 right) set to `value` percent (an int or a float, as logged)."""
        power = float(value)
        if power and not self.motor_power:
            file, line = self.power_cut_at or (None, None)
            where = f" at {file}:{line}" if file else ""
            self.warn_once("12v", f"motor {index} set to {value}: R.stop(){where} cut the 12 V rail, so the "
                                  "motors stay unpowered for the rest of the match (as on the real robot)")
        if self.motors[index - 1] != power:
            self.motors[index - 1] = power
            self.event(EventKind.MOTOR, index=index, value=value)

    def set_motor_power(self, on):
        """Switch the 12 V rail that powers the motor board."""
        if self.motor_power and not on:
            self.power_cut_at = self.where()
        if on != self.motor_power:
            self.motor_power = on
            self.event(EventKind.MOTOR_POWER, on=on)

    @property
    def drive(self):
        """The powers the wheels get: the motors' settings while the 12 V rail is on."""
        return self.motors if self.motor_power else [0.0, 0.0]

    def set_servo(self, index, value):
        if self.servos[index - 1] != value:
            self.servos[index - 1] = value
            self.event(EventKind.SERVO, index=index, value=value)

    def event(self, kind, **fields):
        """Record an event of this robot now: past event_cap in one simulated second (a loop that
        flips a motor), events are counted, not recorded, and one EVENTS_DROPPED event at the next
        one recorded (or when the program ends) says how many, and in which second."""
        if kind not in _UNCAPPED and not self.events_uncapped:
            second = self.clock // NS
            if second != self.events_second:
                self._note_dropped_events()
                self.events_second, self.events_kept = second, 0
            if self.events_kept >= self.event_cap:
                self.events_dropped += 1
                return
            self.events_kept += 1
        self.sink.event(self.clock, self.zone, kind, **fields)

    @contextlib.contextmanager
    def uncapped(self):
        """Record the engine's own events (the motors stopped as the program ends) past the cap."""
        self.events_uncapped = True
        try:
            yield
        finally:
            self.events_uncapped = False

    def _note_dropped_events(self):
        if self.events_dropped:
            self.sink.event(self.clock, self.zone, EventKind.EVENTS_DROPPED, events=self.events_dropped,
                            second=self.events_second)
            self.events_dropped = 0

    def warn(self, message):
        """Tell the program's author something the simulator did not allow (log and event)."""
        file, line = self.where()
        self.event(EventKind.WARNING, message=message, file=file, line=line)
        self._emit(Stream.STDERR, f"[robocon] {message}", file, line)

    def warn_once(self, key, message):
        """`warn(message)` the first time only that this robot meets `key`."""
        if key not in self.warned:
            self.warned.add(key)
            self.warn(message)

    # -- output ------------------------------------------------------------------------------
    def write(self, stream, text):
        """Text the program wrote to stdout or stderr; complete lines go to the log."""
        if not self.in_print:
            self.charge(self.costs.print)
        buffered = self._partial[stream] + text
        if "\n" not in buffered and len(buffered) <= MAX_LINE:
            self._partial[stream] = buffered
            return
        *lines, rest = buffered.split("\n")
        file, line = self.where()
        for text_line in lines:
            self._emit(stream, self._emit_pieces(stream, text_line, file, line), file, line)
        # A line that goes on and on without ending is kept in pieces of MAX_LINE too.
        self._partial[stream] = self._emit_pieces(stream, rest, file, line)

    def _emit_pieces(self, stream, text, file, line):
        """Log `text` in MAX_LINE pieces, each marked as cut; return the rest (<= MAX_LINE)."""
        while len(text) > MAX_LINE:
            self._emit(stream, text[:MAX_LINE] + CUT, file, line)
            text = text[MAX_LINE:]
        return text

    def _emit(self, stream, text, file, line):
        size = len(text.encode("utf-8", "replace"))
        if self.lines_kept >= self.line_cap or self.bytes_kept + size > self.byte_cap:
            self.lines_dropped += 1
            return
        self.lines_kept += 1
        self.bytes_kept += size
        self.sink.log(self.clock, self.zone, stream, text, file, line)

    def where(self, frame=None):
        """The innermost frame of this robot's own code: (file, line), or (None, None)."""
        frame = frame or sys._getframe(1)
        while frame is not None:
            if frame.f_code.co_filename in self.files:
                return frame.f_code.co_filename, frame.f_lineno
            frame = frame.f_back
        return None, None

    def flush_output(self):
        for stream in (Stream.STDOUT, Stream.STDERR):
            if self._partial[stream]:
                text, self._partial[stream] = self._partial[stream], ""
                self._emit(stream, text, None, None)
        self._note_dropped_events()
        if self.lines_dropped:
            self.sink.event(self.clock, self.zone, EventKind.DROPPED, lines=self.lines_dropped)
            self.sink.log(self.clock, self.zone, Stream.STDERR,
                          f"[robocon] {self.lines_dropped} more lines were printed and not kept "
                          f"(the log keeps {self.line_cap} lines or {self.byte_cap} bytes per robot)",
                          None, None)
            self.lines_dropped = 0


def _thread_state(state):
    """Swap in asyncio's per-thread state, (running loop, event loop policy), returning what was
    there. Every robot runs in the one thread, but each has its own as a process of its own
    would: robot 2's asyncio.run() while robot 1's loop is paused in its turn is no clash, and
    asyncio.get_event_loop() gives each robot its own loop."""
    events = sys.modules.get("asyncio.events")
    if events is None:
        return (None, None)
    before = (events._get_running_loop(), events._event_loop_policy)
    loop, events._event_loop_policy = state
    events._set_running_loop(loop)
    return before


def _get_interpreter():
    return {name: read() for name, (read, _) in INTERPRETER_SETTINGS.items()}


def _set_interpreter(settings):
    """Put `settings` (a name -> value subset of INTERPRETER_SETTINGS) in force. The recursion
    limit is set in the greenlet that runs under it: Python refuses a limit below the depth of
    the greenlet that sets it, and a robot's own depth is below its limit."""
    for name, value in settings.items():
        read, write = INTERPRETER_SETTINGS[name]
        if read() != value:
            write(value)


class Scheduler:
    """Gives each live robot its turn, in zone order, up to a simulated-time horizon."""

    def __init__(self, contexts, wall_limit=10.0, heartbeat=None):
        """wall_limit: CPU seconds one turn may take (the backstop; its name is the option's).
        heartbeat: optional int64 array shared with a supervising process: [0] counts turns, [1]
        is the zone + 1 of the robot whose turn is running (0 between turns), so a turn stuck in
        one long C call can be seen from outside (robocon.watchdog)."""
        self.contexts = list(contexts)
        self.wall_limit = wall_limit
        self.heartbeat = heartbeat
        self.main = getcurrent()

    def start(self, ctx, run):
        """Create the robot's greenlet; `run()` is its whole life (load and run the program)."""
        def life():
            ctx.memory.enter(ctx)   # each turn runs under what is left of the robot's memory share
            run()

        g = ContextGreenlet(life, self.main, ctx)
        ctx.parent = self.main
        ctx.greenlet = g

    def run_until(self, horizon):
        """Run every robot whose clock is before `horizon` (ns) until it reaches it or ends."""
        for ctx in self.contexts:
            if ctx.done or ctx.clock >= horizon:
                continue
            ctx.deadline = horizon
            hb = self.heartbeat
            if hb is not None:
                hb[0] += 1
                hb[1] = ctx.zone + 1
            started = _cpu()
            outside = _thread_state(ctx.asyncio)
            settings = _get_interpreter()
            try:
                ctx.greenlet.switch()
            finally:
                ctx.memory.leave(ctx)
                ctx.asyncio = _thread_state(outside)
                _set_interpreter(settings)
            if hb is not None:
                hb[1] = 0
            if ctx.greenlet.dead:
                ctx.done = True
            elapsed = _cpu() - started
            if elapsed > self.wall_limit:
                frame = ctx.greenlet.gr_frame
                file, line = ctx.where(frame) if frame is not None else (None, None)
                raise Backstop(ctx.zone, file, line, elapsed)

    def stop_all(self):
        """End every program still running (the match is over): it unwinds, then its robot stops."""
        for ctx in self.contexts:
            ctx.killed = True
            ctx.deadline = -1
            g = ctx.greenlet
            if g is not None and not g.dead:
                # Its unwinding (a `finally:` of its own) is a turn of its own, watched as any:
                # one that blocks there still ends the match within the limit, naming it.
                hb = self.heartbeat
                if hb is not None:
                    hb[0] += 1
                    hb[1] = ctx.zone + 1
                outside = _thread_state(ctx.asyncio)
                settings = _get_interpreter()
                try:
                    g.throw(GreenletExit)
                finally:
                    ctx.memory.leave(ctx)
                    ctx.asyncio = _thread_state(outside)
                    _set_interpreter(settings)
                    if hb is not None:
                        hb[1] = 0
            ctx.done = True
