"""Hostile or careless programs are contained and reported; the match and the others go on."""

import pytest

from conftest import events, prints

GOOD = """
import time
import robot
R = robot.Robot()
for i in range(4):
    print("tick", i)
    time.sleep(0.5)
"""


def contained(simulate, bad, duration=2, **kwargs):
    alone, _ = simulate({"good.py": GOOD}, duration=duration)
    log, _ = simulate({"good.py": GOOD, "bad.py": bad}, duration=duration, **kwargs)
    assert [(l.t_ns, l.text) for l in log.logs if l.zone == 0] == [(l.t_ns, l.text) for l in alone.logs]
    assert log.result.to_json()["status"] == "complete"
    return log, log.result.to_json()["robots"][1]


def test_print_flood_is_capped_and_counted(simulate, monkeypatch):
    # With the cap lowered to 1,000 lines (the real one is 1,000,000), the lines past it are
    # counted, not kept, and the log says how many.
    from robocon.engine import scheduler

    monkeypatch.setattr(scheduler, "LINE_CAP", 1000)
    log, bad = contained(simulate, "import robot\nR = robot.Robot()\nwhile True:\n    print('spam')\n")
    kept = [l for l in log.logs if l.zone == 1 and l.stream == "stdout"]
    assert len(kept) == 1000
    (dropped,) = events(log, "dropped", zone=1)
    # Each line costs a loop iteration (2 us) and a print (50 us): 2 s / 52 us = 38,461 lines
    # in 2 s, minus Robot() (20 us).
    assert dropped.data["lines"] == (2_000_000_000 - 20_000) // 52_000 + 1 - 1000
    notice = [l.text for l in log.logs if l.zone == 1 and l.stream == "stderr"]
    assert notice and str(dropped.data["lines"]) in notice[-1]


def test_huge_single_line_is_cut(simulate):
    log, bad = contained(simulate, "import sys\nimport robot\nR = robot.Robot()\nsys.stdout.write('x' * 25_000)\n"
                                   "print('done')\n")
    lines = [l.text for l in log.logs if l.zone == 1 and l.stream == "stdout"]
    assert lines[0] == "x" * 10_000 + " [robocon: line cut at 10000 characters]"
    assert lines[1] == lines[0]
    assert lines[2] == "x" * 5_000 + "done"


def test_signal_handler_is_ignored_with_a_warning(simulate):
    log, bad = contained(simulate, "import signal\nimport robot\nR = robot.Robot()\n"
                                   "signal.signal(signal.SIGINT, lambda *a: None)\nprint('still here')\n")
    assert bad["status"] == "finished"
    (warning,) = events(log, "warning", zone=1)
    assert "signal.signal" in warning.data["message"] and warning.data["line"] == 4
    import signal
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_threads_are_refused(simulate):
    log, bad = contained(simulate, "import threading\nimport robot\nR = robot.Robot()\n"
                                   "threading.Thread(target=print).start()\n")
    assert bad["status"] == "crashed" and bad["error"]["type"] == "RuntimeError"
    assert "threads cannot run" in bad["error"]["message"] and bad["error"]["line"] == 4


def test_stdin_reads_end_of_file(simulate):
    log, bad = contained(simulate, "import sys\nimport robot\nR = robot.Robot()\n"
                                   "print(repr(sys.stdin.read()), repr(sys.stdin.readline()))\n")
    assert prints(log, 1) == ["'' ''"]


def test_chdir_is_refused(simulate, tmp_path):
    import os

    before = os.getcwd()
    log, bad = contained(simulate, "import os\nimport robot\nR = robot.Robot()\nos.chdir('/')\n")
    assert os.getcwd() == before
    assert bad["status"] == "crashed" and bad["error"]["type"] == "PermissionError"


def test_missing_module(simulate):
    log, bad = contained(simulate, "import robot\nimport numpyy\n")
    assert bad["status"] == "crashed" and bad["error"]["type"] == "ModuleNotFoundError"
    assert "numpyy" in bad["error"]["message"]


def test_print_flood_byte_cap(simulate, monkeypatch):
    # 'spam' is 4 bytes: a 40,000-byte cap keeps exactly 10,000 lines.
    from robocon.engine import scheduler

    monkeypatch.setattr(scheduler, "BYTE_CAP", 40_000)
    log, bad = contained(simulate, "import robot\nR = robot.Robot()\nwhile True:\n    print('spam')\n")
    assert len([l for l in log.logs if l.zone == 1 and l.stream == "stdout"]) == 10_000
    assert events(log, "dropped", zone=1)[0].data["lines"] > 0


FLIP = """
import time
import robot
R = robot.Robot()
writes = 0
start = time.time()
while time.time() - start < 2.5:
    R.motors[1] = 50
    R.motors[1] = -50
    writes += 2
print(writes)
"""


def test_motor_flipping_is_capped_per_second_and_the_file_opens(simulate):
    # tens of thousands of motor writes a second: past 1,000 events a second (EVENT_CAP) they are
    # counted, not recorded; the file opens (the reader budgets 1,000 a second per robot, x4).
    from robocon.formats.units import EVENT_CAP, NS

    log, bad = contained(simulate, FLIP, duration=3)
    assert bad["status"] == "finished"
    writes = int(prints(log, 1)[0])
    motor = events(log, "motor", zone=1)
    dropped = events(log, "events_dropped", zone=1)
    capped = [e for e in log.events if e.zone == 1 and e.kind not in ("started", "finished", "events_dropped")]
    assert {e.kind for e in capped} == {"wait_start", "motor"}
    per_second = [sum(1 for e in capped if e.t_ns // NS == s) for s in range(3)]
    # Each second flips far past the cap: exactly the cap each (second 2 also the motor's stop).
    assert per_second == [EVENT_CAP, EVENT_CAP, EVENT_CAP + 1]
    assert writes > 10 * EVENT_CAP
    # One note per second that dropped any, saying how many: together with those kept, every write
    # (and the motor stopped as the program ends, recorded past the cap: the viewer must see it).
    assert [e.data["second"] for e in dropped] == [0, 1, 2]
    assert len(motor) + sum(e.data["events"] for e in dropped) == writes + 1
    assert motor[-1].data["value"] == 0 and motor[-1].t_ns == events(log, "finished", zone=1)[0].t_ns
    # The robot's console in the viewer says so.
    from robocon.viewer.model import MatchView

    notes = [c.text for c in MatchView(log).console_lines(1) if "not recorded" in c.text]
    assert notes == [f"{e.data['events']} events (motor, servo, GPIO writes) in second {s} were not recorded "
                     "(over the per-robot cap a second)" for s, e in enumerate(dropped)]
    # Each note stands in time order: at the first event of the next second, or the program's end.
    assert [e.t_ns // NS for e in dropped] == [1, 2, 2]


def test_motor_flipping_file_opens_from_the_command_line(tmp_path):
    import subprocess
    import sys

    (tmp_path / "flip.py").write_text(FLIP.replace("2.5", "1e9"))
    rec = subprocess.run([sys.executable, "-m", "robocon", "record", "flip.py", "--duration", "3", "-q",
                          "-o", "flip.mcap"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert rec.returncode == 0, rec.stderr
    info = subprocess.run([sys.executable, "-m", "robocon", "info", "flip.mcap"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert info.returncode == 0, info.stdout + info.stderr
    assert "over budget" not in info.stdout + info.stderr


# -- what cannot run in simulated time (issue 16): refused at the call, for that robot only ----------

REFUSALS = {
    "subprocess.run(['true'])": ("import subprocess", "PermissionError", "subprocess: a robot program cannot start"),
    "os.system('true')": ("import os", "PermissionError", "os.system(): a robot program cannot start"),
    "os.popen('true')": ("import os", "PermissionError", "os.popen(): a robot program cannot start"),
    "os.execv('/bin/true', ['true'])": ("import os", "PermissionError", "os.execv(): a robot program cannot start"),
    "os.posix_spawn('/bin/true', ['true'], {})": ("import os", "PermissionError", "os.posix_spawn(): a robot"),
    "multiprocessing.Pool(2)": ("import multiprocessing", "PermissionError", "multiprocessing: a robot program"),
    "concurrent.futures.ProcessPoolExecutor().submit(print).result()":
        ("import concurrent.futures", "PermissionError", "multiprocessing: a robot program"),
    "concurrent.futures.ThreadPoolExecutor().submit(print)":
        ("import concurrent.futures", "RuntimeError", "threading.Thread.start(): threads cannot run"),
    "_thread.start_new_thread(print, ())": ("import _thread", "RuntimeError", "_thread.start_new_thread(): threads"),
    "signal.setitimer(signal.ITIMER_REAL, 0.5)": ("import signal", "PermissionError", "signal.setitimer(): a robot"),
    "signal.raise_signal(signal.SIGINT)": ("import signal", "PermissionError", "signal.raise_signal(): a robot"),
    "os.kill(os.getpid(), 9)": ("import os", "PermissionError", "os.kill(): a robot program cannot send"),
    "socket.socket()": ("import socket", "PermissionError", "socket.socket(): a robot program has no network"),
    "socket.create_connection(('localhost', 80))": ("import socket", "PermissionError", "socket.create_connection()"),
    "socket.gethostbyname('localhost')": ("import socket", "PermissionError", "socket.gethostbyname(): a robot"),
    "urllib.request.urlopen('http://localhost:1/')": ("import urllib.request", "URLError", "<urlopen error"),
    "resource.setrlimit(resource.RLIMIT_CPU, (1, 1))": ("import resource", "PermissionError", "resource.setrlimit()"),
    "sys.settrace(print)": ("import sys", "PermissionError", "sys.settrace(): a robot program cannot change"),
    "faulthandler.enable()": ("import faulthandler", "PermissionError", "faulthandler.enable(): a robot program"),
    "asyncio.run(asyncio.to_thread(print))": ("import asyncio", "RuntimeError", "threading.Thread.start(): threads"),
    "signal.pause()": ("import signal", "PermissionError", "signal.pause(): a robot program cannot"),
    "import greenlet; greenlet.greenlet(os.fork).switch()": ("import os", "RuntimeError", "greenlet: a program's own coroutines"),
}


@pytest.mark.parametrize("call", sorted(REFUSALS))
def test_what_cannot_run_in_simulated_time_is_refused_at_the_call(simulate, call):
    imports, error, says = REFUSALS[call]
    log, bad = contained(simulate, f"{imports}\nimport robot\nR = robot.Robot()\n{call}\nprint('not reached')\n")
    assert bad["status"] == "crashed", bad
    assert (bad["error"]["type"], bad["error"]["file"], bad["error"]["line"]) == (error, "bad.py", 4)
    assert bad["error"]["message"].startswith(says)
    assert prints(log, 1) == []


def test_a_refusal_can_be_caught_and_the_program_goes_on(simulate):
    log, bad = contained(simulate, """
        import os
        import robot
        R = robot.Robot()
        try:
            os.fork()
        except OSError as exc:
            print(type(exc).__name__)
        print("on")
    """)
    assert prints(log, 1) == ["PermissionError", "on"] and bad["status"] == "finished"


def test_a_socketpair_stays_inside_the_robot(simulate):
    log, bad = contained(simulate, """
        import socket
        import robot
        R = robot.Robot()
        a, b = socket.socketpair()
        a.sendall(b"ping")
        print(b.recv(4))
    """)
    assert prints(log, 1) == ["b'ping'"]


def test_each_robot_has_its_own_signal_table(simulate):
    import signal

    before = {n: signal.getsignal(n) for n in (signal.SIGINT, signal.SIGTERM, signal.SIGALRM)}
    program = """
        import signal
        import robot
        R = robot.Robot()
        print(signal.getsignal(signal.SIGINT) is signal.default_int_handler, signal.getsignal(signal.SIGPIPE))
        old = signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print(old, signal.getsignal(signal.SIGTERM), signal.set_wakeup_fd(5), signal.set_wakeup_fd(-1))
    """
    log, _ = simulate({"a.py": program, "b.py": program}, duration=1)
    # (SIG_DFL is 0 and SIG_IGN 1, printed as numbers by Python 3.11)
    assert prints(log, 0) == prints(log, 1) == ["True 1", "0 1 -1 5"]
    # The program set a handler itself, so it is told the simulator handles signals.
    assert [w.data["line"] for w in events(log, "warning", zone=0)] == [6]
    assert {n: signal.getsignal(n) for n in before} == before


ASYNC = """
import asyncio
import time
import robot
R = robot.Robot()


async def count(n):
    for i in range(n):
        await asyncio.sleep(0.25)
    return round(time.time() % 100, 3)

loop = asyncio.get_event_loop()
print("loop", loop.run_until_complete(count(4)))
print("run", asyncio.run(count(2)))
print("closed", loop.is_closed())
"""


def test_two_robots_run_asyncio_each_on_its_own_loop(simulate):
    log, _ = simulate({"a.py": ASYNC, "b.py": ASYNC}, duration=3)
    # 4 sleeps of 0.25 s, then 2 more: the simulated clock (the epoch ends in ...00.0 s).
    assert prints(log, 0) == prints(log, 1) == ["loop 1.0", "run 1.5", "closed False"]
    assert [r["status"] for r in log.result.to_json()["robots"]] == ["finished", "finished"]


def test_asyncio_waiting_for_nothing_sleeps_out_the_match(simulate):
    log, bad = contained(simulate, """
        import asyncio
        import robot
        R = robot.Robot()
        print("waiting")
        asyncio.run(asyncio.Event().wait())
    """)
    assert prints(log, 1) == ["waiting"] and bad["status"] == "running"


SWAP = """
import io
import sys
import time
import robot
R = robot.Robot()
mine = io.StringIO()
sys.stdout = mine
print("kept in my buffer")
sys.stderr.write("still logged\\n")
time.sleep(1)
sys.stdout = sys.__stdout__
print("buffer", repr(mine.getvalue()))
sys.stdin = io.StringIO("typed\\n")
print("stdin", repr(sys.stdin.readline()))
del sys.stdout
print("gone")
"""


def test_assigned_streams_are_the_robots_own(simulate):
    log, bad = contained(simulate, SWAP)
    assert prints(log, 1) == ["buffer 'kept in my buffer\\n'", "stdin 'typed\\n'"]
    assert [l.text for l in log.logs if l.zone == 1 and l.stream == "stderr"] == ["still logged"]
    import sys
    import types

    assert type(sys) is types.ModuleType    # the real module is itself again after the match


def test_exec_eval_and_compile_behave_as_python_and_cost_time(simulate):
    log, bad = contained(simulate, '''
        from __future__ import annotations
        import ast
        import builtins
        import collections
        import time
        import robot
        R = robot.Robot()

        def timed(what, f):
            start = time.time()
            result = f()
            print(what, round(time.time() - start - 0.00001, 6), result)

        def local():
            x = 20
            exec("y = x + 1")
            return eval(" x * 2"), locals()["y"]

        timed("local", local)
        timed("builtins", lambda: builtins.exec("for i in range(1000): pass"))
        timed("ast", lambda: exec(compile(ast.parse("while len(l) < 500: l.append(0)"), "<t>", "exec"), {"l": []}))
        timed("tree", lambda: type(compile("x = 1", "<t>", "exec", ast.PyCF_ONLY_AST)).__name__)
        ns = {}
        exec("def f(a: int): pass\\nimport robot", ns)
        print(ns["f"].__annotations__, ns["robot"].Robot is robot.Robot, ns["__builtins__"]["open"] is open)
        Point = collections.namedtuple("Point", "x y")
        timed("namedtuple", lambda: [Point(i, i) for i in range(10)][-1])
        exec("x = (")
    ''')
    assert prints(log, 1) == [
        "local 2e-06 (40, 21)",        # no loop: only the call of local() (2 us)
        "builtins 0.002002 None",      # 1,000 iterations of 2 us, and the lambda's call
        "ast 0.001002 None",           # 500 iterations: a compiled syntax tree is instrumented too
        "tree 2e-06 Module",           # an AST is what the program asked for: nothing runs
        "{'a': 'int'} True True",      # __future__ inherited; the robot's own builtins and import
        "namedtuple 2.2e-05 Point(x=9, y=9)",   # 10 items and the lambda: the standard library's
    ]                                           # own exec (namedtuple's __new__) is not charged
    assert (bad["error"]["type"], bad["error"]["line"]) == ("SyntaxError", 29)


def test_python2_exec_statement_costs_time(simulate):
    log, _ = simulate({"old.py": """
        import time
        import robot
        R = robot.Robot()
        start = time.time()
        exec "for i in range(1000): pass"
        print "took", round(time.time() - start, 6)
    """}, duration=1)
    assert prints(log, 0) == ["took 0.00201"]


def test_python2_program_assigns_its_own_stdout(simulate):
    log, bad = contained(simulate, """
        import sys
        import StringIO
        import robot
        R = robot.Robot()
        mine = StringIO.StringIO()
        sys.stdout = mine
        print "hidden", 1
        sys.stdout = sys.__stdout__
        print "kept", repr(mine.getvalue())
    """)
    assert prints(log, 1) == ["kept 'hidden 1\\n'"]


def test_select_waits_in_simulated_time(simulate):
    # Nothing but the robot can make its descriptors ready: waiting 2.5 s is sleeping 2.5 s
    # (never real time), and a socketpair's ready end is seen at once.
    log, bad = contained(simulate, """
        import select
        import socket
        import time
        import robot
        R = robot.Robot()
        start = time.time()
        print(select.select([], [], [], 1.5), round(time.time() - start, 3))
        a, b = socket.socketpair()
        a.send(b"x")
        print(len(select.select([b], [], [], 10)[0]), round(time.time() - start, 3))
    """, duration=2)
    assert prints(log, 1) == ["([], [], []) 1.5", "1 1.5"]


def test_poll_and_epoll_wait_in_simulated_time(simulate):
    # The same for select.poll() (milliseconds) and select.epoll() (seconds): a wait for what
    # nothing else can make ready is a sleep; what is ready is seen at once.
    log, bad = contained(simulate, """
        import select
        import socket
        import time
        import robot
        R = robot.Robot()
        a, b = socket.socketpair()
        start = time.time()
        p = select.poll()
        p.register(b, select.POLLIN)
        print(p.poll(500), round(time.time() - start, 3))
        with select.epoll() as e:
            e.register(b.fileno(), select.EPOLLIN)
            print(e.poll(0.25), round(time.time() - start, 3))
            a.send(b"x")
            print(len(e.poll(10)), len(p.poll()), round(time.time() - start, 3))
    """, duration=2)
    assert prints(log, 1) == ["[] 0.5", "[] 0.75", "1 1 0.75"]


WAITS = """
    import queue
    import sched
    import threading
    import time
    import robot
    R = robot.Robot()
    def took(what, result, start):
        print(what, result, round(time.monotonic() - start, 3))
    start = time.monotonic()
    took("event", threading.Event().wait(0.5), start)
    lock = threading.Lock()
    lock.acquire()
    start = time.monotonic()
    took("lock", lock.acquire(timeout=0.25), start)
    took("held", lock.acquire(False), start)
    lock.release()
    with lock:
        took("with", lock.locked(), start)
    cond = threading.Condition()
    with cond:
        start = time.monotonic()
        took("condition", cond.wait(0.25), start)
        took("wait_for", cond.wait_for(lambda: False, timeout=0.125), start)
    start = time.monotonic()
    took("semaphore", threading.Semaphore(0).acquire(timeout=0.25), start)
    q = queue.Queue()
    start = time.monotonic()
    try:
        q.get(timeout=0.5)
    except queue.Empty:
        took("queue", "empty", start)
    q.put(7)
    took("queue", q.get(timeout=5), start)
    start = time.monotonic()
    try:
        queue.SimpleQueue().get(timeout=0.25)
    except queue.Empty:
        took("simple", "empty", start)
    s = sched.scheduler()
    start = time.monotonic()
    s.enter(0.5, 1, lambda: took("sched", "ran", start))
    s.run()
    e = threading.Event()
    e.set()
    start = time.monotonic()
    took("set", e.wait(10), start)
    print("waiting for good")
    threading.Event().wait()
    print("not reached")
"""

WAITED = ["event False 0.5", "lock False 0.25", "held False 0.25", "with True 0.25", "condition False 0.25",
          "wait_for False 0.375", "semaphore False 0.25", "queue empty 0.5", "queue 7 0.5",
          "simple empty 0.25", "sched ran 0.5", "set True 0.0", "waiting for good"]


def test_waits_on_locks_events_and_queues_pass_simulated_time(simulate):
    # A robot has no other thread, so nothing can set its event or release its lock while it
    # waits: Event().wait(0.5) is a sleep of 0.5 s of the robot's own time (the clock reads
    # exactly that, so no real time was waited), and a wait for good waits out the match with
    # a warning at its line; the other robot is untouched.
    log, bad = contained(simulate, WAITS, duration=5)
    assert prints(log, 1) == WAITED and bad["status"] == "running"
    [warning] = events(log, "warning", zone=1)
    assert warning.data["line"] == WAITS.count("\n") - 1 and "waits for good" in warning.data["message"]


def test_waits_pass_simulated_time_with_untrusted_too(simulate):
    # queue is on --untrusted's allowlist (threading is not): its waits are sleeps there too.
    log, bad = contained(simulate, """
        import queue
        import time
        import robot
        R = robot.Robot()
        start = time.monotonic()
        try:
            queue.Queue().get(timeout=0.5)
        except queue.Empty:
            print("queue", round(time.monotonic() - start, 3))
        try:
            queue.SimpleQueue().get(timeout=0.25)
        except queue.Empty:
            print("simple", round(time.monotonic() - start, 3))
    """, duration=3, extra="untrusted = true\n")
    assert prints(log, 1) == ["queue 0.5", "simple 0.75"], bad.get("error")
    assert bad["status"] == "finished"


def test_the_shared_streams_cannot_be_changed_by_a_robot(simulate):
    # Every robot's sys.stdout is one object (it passes each robot's writes to its own log):
    # replacing its `write` would silence the others, so it is read-only, as a real stream's is.
    log, bad = contained(simulate, """
        import sys
        import robot
        R = robot.Robot()
        for name, stream in (("stdout", sys.stdout), ("stderr", sys.stderr), ("stdin", sys.stdin)):
            try:
                stream.write = lambda text: 0
            except AttributeError as exc:
                print(name, "refused:", exc)
        try:
            del sys.stdout.flush
        except AttributeError as exc:
            print("del refused")
        print("still printing")
    """)
    assert prints(log, 1) == [
        "stdout refused: sys.stdout's attribute 'write' is read-only (assign sys.stdout itself to a stream of "
        "your own: it stays this robot's)",
        "stderr refused: sys.stderr's attribute 'write' is read-only (assign sys.stderr itself to a stream of "
        "your own: it stays this robot's)",
        "stdin refused: sys.stdin's attribute 'write' is read-only (assign sys.stdin itself to a stream of "
        "your own: it stays this robot's)",
        "del refused", "still printing"]
