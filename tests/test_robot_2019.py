"""The 2019 library as it really behaved, item by item (shared/reference/robot-2019-conformance.md).

Each expected value below is the "real 2019" column: what systemetric/robot did under Python 2.7,
exception types included (our messages may differ). Where SPEC 3 says otherwise the test says so.
One robot program runs every item inside a match and prints `item -> outcome`.
"""

import math

import pytest

from conftest import events, prints

# Runs one item and prints `name -> type value` or `name -> raises Type`: both programs use it.
ROW = r'''
def row(name, fn):
    try:
        value = fn()
    except Exception as e:
        print("%s -> raises %s" % (name, type(e).__name__))
    else:
        print("%s -> %s %r" % (name, type(value).__name__, value))
'''

PROGRAM = r'''
import inspect
import robot
from robot import *
''' + ROW + r'''
def assign(target, index, value):
    def go():
        target[index] = value
        return target[index]
    return go

def set_mode(pin, mode):
    def go():
        pin.mode = mode
        return pin.mode
    return go

import robot.vision, robot.wrapper, robot.greengiant, robot.cytron, robot.log
row("module.__all__", lambda: robot.__all__)
row("module classes", lambda: [robot.Robot.__name__, robot.NoCameraPresent.__name__])
def star_names():
    ns = {}
    exec("from robot import *", ns)
    return sorted(n for n in ns if not n.startswith("__"))
row("star import names", star_names)
row("module public names", lambda: sorted(n for n in vars(robot) if not n.startswith("_")))
row("import names", lambda: [m.__name__ for m in (robot.vision, robot.wrapper, robot.greengiant, robot.cytron, robot.log)])
v = robot.vision
row("vision constants", lambda: (v.MARKER_BUCKET_SIDE, v.MARKER_BUCKET_END, v.FOCAL_LENGTH_MM, v.SENSOR_WIDTH_MM, v.SENSOR_HEIGHT_MM))
row("vision marker_offsets", lambda: sorted(v.marker_offsets.items()))
row("vision marker_sizes", lambda: sorted(v.marker_sizes.items()))
row("vision group counts", lambda: v.marker_group_counts["dev"])
row("vision luts", lambda: [tuple(v.marker_luts["dev"]["A"][z][c]) for z, c in ((0, 42), (1, 45), (0, 54), (0, 72), (0, 23), (0, 41))])
row("vision tables", lambda: (sorted(v.picamera_focal_lengths.items()), v.usbcamera_focal_lengths == v.picamera_focal_lengths,
                               v.usbcamera_focal_lengths is not v.picamera_focal_lengths))
row("vision tuple types", lambda: [(t.__name__, t._fields) for t in (v.MarkerInfo, v.ImageCoord, v.WorldCoord, v.PolarCoord,
                                                                    v.Orientation, v.Point, v.MarkerBase, v.Marker)])
row("vision.Marker mro", lambda: [c.__name__ for c in v.Marker.__mro__])
row("vision names", lambda: (v.MARKER_ARENA, v.MARKER_TOKEN, v.TOKEN_NONE, v.TOKEN_ORE, v.TOKEN_GOLD, v.TOKEN_FOOLS_GOLD))
row("vision has", lambda: [hasattr(v, n) for n in ("marker_luts", "create_marker_lut", "Vision", "Timer")])
row("Robot public names", lambda: sorted(n for n in vars(Robot) if not n.startswith("_")))
row("init argspec", lambda: inspect.getfullargspec(Robot.init).args)
row("argspecs", lambda: [(name, a.args, a.defaults, a.varargs, a.varkw) for name, a in
                         ((name, inspect.getfullargspec(getattr(Robot, name)))
                          for name in ("__init__", "setup", "see", "stop", "off", "wait_start"))])
row("setup is a classmethod", lambda: isinstance(vars(Robot)["setup"], classmethod))
row("NoCameraPresent", lambda: ([c.__name__ for c in NoCameraPresent.__mro__], str(NoCameraPresent())))
R = Robot()
row("R public attrs", lambda: sorted(n for n in vars(R) if not n.startswith("_")))
row("R.startfifo", lambda: R.startfifo)
row("R start info", lambda: (R.zone, R.mode, R.arena, R.usbkey, hasattr(R, "vision")))
row("R.gpio", lambda: (len(R.gpio), R.gpio[0]))
row("board public names", lambda: [sorted(n for n in dir(b) if not n.startswith("_")) for b in (R.motors, R.servos, R.gpio[1])])
row("types", lambda: [type(x).__name__ for x in (R.motors, R.servos, R.gpio, R.gpio[1], R.vision)])
row("init()", lambda: R.init())
row("init(None)", lambda: R.init(None))

m = R.motors
row("motors initial", lambda: (m[1], m[2]))
for bad in ("0", "3", "-1", "'1'"):
    row("motors[%s] read" % bad, lambda: m[eval(bad)])
row("motors[1.0] read", lambda: m[1.0])
row("motors[True] read", lambda: m[True])
row("motors[0] = 10", assign(m, 0, 10))
for value in ("50", "20.5", "150", "-150", "-30", "-0.0", "True", "'50'", "None", "float('nan')"):
    row("motors[1] = %s" % value, assign(m, 1, eval(value)))
row("len(motors)", lambda: len(m))
row("list(motors)", lambda: list(m))
def stop():
    m[1] = 30
    m.stop()
    return [m[1], m[2]]
row("motors.stop()", stop)

s = R.servos
row("servos initial", lambda: s[1])
for bad in ("0", "5", "-1"):
    row("servos[%s] read" % bad, lambda: s[eval(bad)])
row("servos[True] read", lambda: s[True])
row("servos[5] = 10", assign(s, 5, 10))
for value in ("50", "100", "-100", "150", "178", "179", "200", "300", "-300", "50.0", "12.5", "True", "'50'", "None"):
    row("servos[2] = %s" % value, assign(s, 2, eval(value)))
row("len(servos)", lambda: len(s))
def servos_off():
    s[1] = 100
    s.off()
    return s[1]
row("servos.off()", servos_off)

p = R.gpio[1]
row("gpio mode initial", lambda: p.mode)
row("digital read (None)", lambda: p.digital)
row("analog read (None)", lambda: p.analog)
row("mode = OUTPUT", set_mode(p, OUTPUT))
def write_digital():
    p.digital = True
row("digital = True (OUTPUT)", write_digital)
def write_digital_1():
    p.digital = 1
row("digital = 1 (OUTPUT)", write_digital_1)
row("digital read (OUTPUT)", lambda: p.digital)
row("mode = INPUT", set_mode(p, INPUT))
row("digital read (INPUT)", lambda: p.digital)
row("analog read (INPUT)", lambda: p.analog)
row("mode = INPUT_ANALOG", set_mode(p, INPUT_ANALOG))
row("analog read (INPUT_ANALOG)", lambda: p.analog)
row("mode = INPUT_PULLUP", set_mode(p, INPUT_PULLUP))
row("digital read (INPUT_PULLUP)", lambda: p.digital)
row("analog read (INPUT_PULLUP)", lambda: p.analog)
def set_analog():
    p.analog = 1.0
row("analog = 1.0", set_analog)
row("gpio[2].mode = 7", set_mode(R.gpio[2], 7))
row("gpio[3].mode = 'OUTPUT'", set_mode(R.gpio[3], "OUTPUT"))
row("gpio[3].mode after", lambda: R.gpio[3].mode)
row("gpio[4].mode = None", set_mode(R.gpio[4], None))
row("gpio[4].mode = True", set_mode(R.gpio[4], True))

row("see() type", lambda: type(R.see()).__name__)
row("see(stats=True)", lambda: (lambda r: (type(r).__name__, len(r), type(r[0]).__name__, sorted(r[1]), sorted({type(t).__name__ for t in r[1].values()})))(R.see(stats=True)))
for res in ("(1, 2)", "(480, 640)", "'640x480'", "[640, 480]"):
    row("see(res=%s)" % res, lambda: R.see(res=eval(res)))
row("see(res=(640.0, 480.0))", lambda: [mk.res for mk in R.see(res=(640.0, 480.0))])
row("see(res=None)", lambda: [mk.res for mk in R.see(res=None)])
row("see(save=False)", lambda: type(R.see(save=False)).__name__)
mk = R.see()[0]
row("marker shape", lambda: (type(mk.info.code).__name__, mk.dist == mk.centre.polar.length, sorted(vars(mk)),
                             [tuple(vx.polar) for vx in mk.vertices], type(mk.vertices).__name__))

def stop_then():
    R.stop()
    after = [m[1], m[2]]
    m[1] = 30
    return after, m[1]
m[1] = m[2] = 30
s[1] = 100
def off():
    returned = R.off()
    return [m[1], m[2]], returned, s[1]
row("R.off()", off)
row("wait_start_blink() once started", R.wait_start_blink)
row("R.stop() then motors[1] = 30", stop_then)
row("see(res=(1296, 736))", lambda: [mk.res for mk in R.see(res=(1296, 736))][:1])
row("see() after", lambda: [mk.res for mk in R.see()][:1])
'''

# The real 2019 column, item by item.
REAL = {
    "module public names": "list ['INPUT', 'INPUT_ANALOG', 'INPUT_PULLUP', 'MARKER_ARENA', 'MARKER_TOKEN', "
                           "'NoCameraPresent', 'OUTPUT', 'Robot', 'TOKEN_FOOLS_GOLD', 'TOKEN_GOLD', 'TOKEN_NONE', "
                           "'TOKEN_ORE', 'cytron', 'greengiant', 'log', 'vision', 'wrapper']",
    "import names": "list ['robot.vision', 'robot.wrapper', 'robot.greengiant', 'robot.cytron', 'robot.log']",
    "vision constants": "tuple ('bucket-side', 'bucket-end', 4.0, 3.674, 2.76)",
    "vision marker_offsets": "list [('arena', 0), ('bucket-end', 76), ('bucket-side', 72), ('token', 32)]",
    "vision marker_sizes": "list [('arena', 0.20833333333333334), ('bucket-end', 0.08333333333333334), "
                           "('bucket-side', 0.08333333333333334), ('token', 0.08333333333333334)]",
    "vision group counts": "list [('arena', 24), ('token', 40), ('bucket-side', 4), ('bucket-end', 4)]",
    "vision luts": "list [(42, 'token', 'gold', 10, 0.08333333333333334), (45, 'token', 'gold', 13, "
                   "0.08333333333333334), (54, 'token', 'fools-gold', 22, 0.08333333333333334), "
                   "(72, 'bucket-side', 'none', 0, 0.08333333333333334), (23, 'arena', 'none', 23, "
                   "0.20833333333333334), (41, 'token', 'ore', 9, 0.08333333333333334)]",
    "module.__all__": "list ['Robot', 'NoCameraPresent', 'OUTPUT', 'INPUT', 'INPUT_ANALOG', 'INPUT_PULLUP', "
                      "'MARKER_ARENA', 'MARKER_TOKEN', 'TOKEN_NONE', 'TOKEN_ORE', 'TOKEN_GOLD', 'TOKEN_FOOLS_GOLD']",
    "module classes": "list ['Robot', 'NoCameraPresent']",
    "star import names": "list ['INPUT', 'INPUT_ANALOG', 'INPUT_PULLUP', 'MARKER_ARENA', 'MARKER_TOKEN', "
                         "'NoCameraPresent', 'OUTPUT', 'Robot', 'TOKEN_FOOLS_GOLD', 'TOKEN_GOLD', 'TOKEN_NONE', "
                         "'TOKEN_ORE']",
    "vision tables": "tuple ([((640, 480), (463, 463)), ((1296, 736), (962, 962)), ((1296, 976), (955, 955)), "
                     "((1920, 1088), (2431, 2431)), ((1920, 1440), (1393, 1395))], True, True)",
    "vision tuple types": "list [('MarkerInfo', ('code', 'marker_type', 'token_type', 'offset', 'size')), "
                          "('ImageCoord', ('x', 'y')), ('WorldCoord', ('x', 'y', 'z')), "
                          "('PolarCoord', ('length', 'rot_x', 'rot_y')), ('Orientation', ('rot_x', 'rot_y', 'rot_z')), "
                          "('Point', ('image', 'world', 'polar')), "
                          "('Marker', ('info', 'timestamp', 'res', 'vertices', 'centre', 'orientation')), "
                          "('Marker', ('info', 'timestamp', 'res', 'vertices', 'centre', 'orientation'))]",
    "vision.Marker mro": "list ['Marker', 'Marker', 'tuple', 'object']",
    "vision names": "tuple ('arena', 'token', 'none', 'ore', 'gold', 'fools-gold')",
    "vision has": "list [True, True, True, True]",
    "Robot public names": "list ['init', 'off', 'see', 'setup', 'stop', 'wait_start', 'wait_start_blink']",
    "init argspec": "list ['self', 'bus']",
    "argspecs": "list [('__init__', ['self', 'quiet', 'init', 'config_logging', 'use_usb_camera'], "
                "(False, True, True, False), None, None), "
                "('setup', ['cls', 'quiet', 'config_logging', 'use_usb_camera'], (False, True, False), None, None), "
                "('see', ['self', 'res', 'stats', 'save'], ((640, 480), False, True), None, None), "
                "('stop', ['self'], None, None, None), ('off', ['self'], None, None, None), "
                "('wait_start', ['self'], None, None, None)]",
    "setup is a classmethod": "bool True",
    "NoCameraPresent": "tuple (['NoCameraPresent', 'Exception', 'BaseException', 'object'], 'No camera found.')",
    "R public attrs": "list ['arena', 'gpio', 'mode', 'motors', 'servos', 'startfifo', 'usbkey', 'vision', 'zone']",
    "R.startfifo": "str '/tmp/shepherd-fifo-robocon'",    # a path, as the competition software passed
    "R start info": "tuple (0, 'dev', 'A', None, True)",
    "R.gpio": "tuple (5, None)",
    "board public names": "list [['stop'], ['off'], ['analog', 'digital', 'mode']]",
    "types": "list ['CytronBoard', 'GreenGiantPWM', 'list', 'GreenGiantGPIOPin', 'Vision']",
    "init()": "raises TypeError",
    "init(None)": "raises AlreadyInitialised",
    "motors initial": "tuple (0, 0)",
    "motors[0] read": "raises IndexError",
    "motors[3] read": "raises IndexError",
    "motors[-1] read": "raises IndexError",
    "motors['1'] read": "raises IndexError",
    "motors[1.0] read": "raises TypeError",
    "motors[True] read": "int 0",
    "motors[0] = 10": "raises IndexError",
    "motors[1] = 50": "int 50",
    "motors[1] = 20.5": "float 20.5",
    "motors[1] = 150": "int 100",
    "motors[1] = -150": "int -100",
    "motors[1] = -30": "int -30",
    "motors[1] = -0.0": "int 0",
    "motors[1] = True": "int 1",
    "motors[1] = '50'": "raises TypeError",
    "motors[1] = None": "raises TypeError",
    "motors[1] = float('nan')": "int 0",
    "len(motors)": "raises TypeError",
    "list(motors)": "list []",
    "motors.stop()": "list [0, 0]",
    "servos initial": "int 0",
    "servos[0] read": "raises IndexError",
    "servos[5] read": "raises IndexError",
    "servos[-1] read": "raises IndexError",
    "servos[True] read": "int 0",
    "servos[5] = 10": "raises IndexError",
    "servos[2] = 50": "int 0",
    "servos[2] = 100": "int 100",
    "servos[2] = -100": "int -100",
    "servos[2] = 150": "int 100",
    "servos[2] = 178": "int 100",
    "servos[2] = 179": "int 100",
    "servos[2] = 200": "int 179",
    "servos[2] = 300": "int 179",
    "servos[2] = -300": "int -180",
    "servos[2] = 50.0": "raises TypeError",
    "servos[2] = 12.5": "raises TypeError",
    "servos[2] = True": "int 0",
    "servos[2] = '50'": "raises TypeError",
    "servos[2] = None": "raises TypeError",
    "len(servos)": "raises TypeError",
    "servos.off()": "int 0",
    "gpio mode initial": "NoneType None",
    "digital read (None)": "raises ValueError",
    "analog read (None)": "raises ValueError",
    "mode = OUTPUT": "int 0",
    "digital = True (OUTPUT)": "NoneType None",
    "digital = 1 (OUTPUT)": "NoneType None",
    "digital read (OUTPUT)": "raises ValueError",
    "mode = INPUT": "int 1",
    # SPEC 3: with nothing connected an INPUT pin reads False (the 2019 run's stand-in board said True).
    "digital read (INPUT)": "bool False",
    "analog read (INPUT)": "raises ValueError",
    "mode = INPUT_ANALOG": "int 2",
    "analog read (INPUT_ANALOG)": "float 0.0",
    "mode = INPUT_PULLUP": "int 3",
    "digital read (INPUT_PULLUP)": "bool True",
    "analog read (INPUT_PULLUP)": "float 0.0",
    "analog = 1.0": "raises AttributeError",
    "gpio[2].mode = 7": "int 7",
    "gpio[3].mode = 'OUTPUT'": "raises TypeError",
    "gpio[3].mode after": "str 'OUTPUT'",      # the library stored it before the board refused it
    "gpio[4].mode = None": "raises TypeError",
    "gpio[4].mode = True": "bool True",
    "see() type": "str 'list'",
    "see(stats=True)": "tuple ('tuple', 2, 'list', ['cam', 'find_markers', 'manipulation'], ['float'])",
    "see(res=(1, 2))": "raises ValueError",
    "see(res=(480, 640))": "raises ValueError",
    "see(res='640x480')": "raises ValueError",
    "see(res=[640, 480])": "raises TypeError",
    "see(res=(640.0, 480.0))": "list [(640.0, 480.0)]",
    "see(res=None)": "list [None]",
    "see(save=False)": "str 'list'",
    "marker shape": "tuple ('int', True, ['dist', 'rot_y'], [(0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0)], 'list')",
    "R.off()": "tuple ([30, 30], None, 100)",
    # Started already, so it lights the status LED and returns (test_wait_start_blink_lights_the_led).
    "wait_start_blink() once started": "NoneType None",
    "R.stop() then motors[1] = 30": "tuple ([0, 0], 30)",
    # SPEC 3: the real robot raised UnboundLocalError here and then hung every later see(); the
    # simulator works and warns once (test_see.test_other_resolutions_work_with_one_warning).
    "see(res=(1296, 736))": "list [(1296, 736)]",
    "see() after": "list [(640, 480)]",
}


@pytest.fixture(scope="module")
def conformance(tmp_path_factory):
    from conftest import write_match
    from robocon.engine.config import load_match
    from robocon.engine.match import run_match
    from robocon.formats.reader import read_match

    folder = tmp_path_factory.mktemp("conformance")
    match = write_match(folder, {"main.py": PROGRAM}, duration=30)
    log = read_match(run_match(load_match(match), folder / "m.mcap").path)
    robot = log.result.to_json()["robots"][0]
    assert robot["status"] == "finished", robot
    outcome = {}
    for line in prints(log, 0):
        name, _, value = line.partition(" -> ")
        if name in outcome:
            raise AssertionError(f"{name} printed twice")
        outcome[name] = value
    return outcome, log


@pytest.mark.parametrize("item", list(REAL))
def test_as_the_2019_library_did(conformance, item):
    outcome, _ = conformance
    assert outcome[item] == REAL[item]


def test_every_item_was_run(conformance):
    outcome, _ = conformance
    assert sorted(outcome) == sorted(REAL)


def test_the_12v_rail_stays_cut(conformance):
    # After R.stop() the motors read back what was written but the robot does not move, and one
    # warning names the line that wrote them.
    _, log = conformance
    warnings = [e.data for e in events(log, "warning") if "12 V" in e.data["message"]]
    assert len(warnings) == 1 and warnings[0]["file"] == "main.py"
    line = PROGRAM.splitlines()[warnings[0]["line"] - 1]
    assert line.strip() == "m[1] = 30"
    assert "R.stop() at main.py:" in warnings[0]["message"]
    power = [e.data["on"] for e in events(log, "motor_power")]
    assert power == [False]
    stopped = next(e.t_ns for e in events(log, "motor_power"))
    poses = log.poses[:, 0]
    after = [i for i, t in enumerate(log.pose_times) if t > stopped + 2 * 10**8]
    assert after and all(math.hypot(*(poses[i, :2] - poses[after[0], :2])) < 1e-6 for i in after)


def test_wait_start_blink_lights_the_led(conformance):
    # wait_start_blink() blinks the status LED until the start signal; the match has started, so
    # it leaves the LED on and returns at once, as the library did once the start had come.
    _, log = conformance
    assert [e.data for e in events(log, "status_led")] == [{"on": True}]


SETUP = r'''
import robot
''' + ROW + r'''
R = robot.Robot.setup()
row("see() before init", lambda: R.see())
row("zone before the start", lambda: R.zone)
row("init(1)", lambda: R.init(1))
row("init(1) again", lambda: R.init(1))
row("see() before the start", lambda: R.see())
row("wait_start()", lambda: R.wait_start())
row("start info", lambda: (R.zone, R.mode, R.arena))
row("see() once started", lambda: type(R.see()).__name__)
'''


def test_setup_then_init_and_start_as_the_library(simulate):
    # Robot.setup() makes the pins only; see() before init(bus) raises NoCameraPresent (no
    # `vision` yet), R.zone exists once the start signal has come, and before it see() fails
    # looking up self.mode (AttributeError), as wrapper.py does.
    log, _ = simulate({"main.py": SETUP}, duration=3)
    assert prints(log, 0) == [
        "see() before init -> raises NoCameraPresent",
        "zone before the start -> raises AttributeError",
        "init(1) -> NoneType None",
        "init(1) again -> raises AlreadyInitialised",
        "see() before the start -> raises AttributeError",
        "wait_start() -> NoneType None",
        "start info -> tuple (0, 'dev', 'A')",
        "see() once started -> str 'list'",
    ]
