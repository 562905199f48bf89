"""The `robot` module as programs see it (SPEC 3): names, values and the real error rules."""

from conftest import events, prints


def run_one(simulate, source, **kwargs):
    log, _ = simulate({"main.py": source}, **kwargs)
    return log, log.result.to_json()["robots"][0]


def test_exported_names_and_values(simulate):
    log, robot = run_one(simulate, """
        import robot
        from robot import *
        import robot.vision
        print(sorted(robot.__all__))
        print(OUTPUT, INPUT, INPUT_ANALOG, INPUT_PULLUP)
        print(MARKER_ARENA, MARKER_TOKEN, TOKEN_NONE, TOKEN_ORE, TOKEN_GOLD, TOKEN_FOOLS_GOLD)
        print(robot.vision.picamera_focal_lengths[(640, 480)], robot.vision.picamera_focal_lengths[(1920, 1440)])
        print(sorted(robot.vision.usbcamera_focal_lengths) == sorted(robot.vision.picamera_focal_lengths))
        print(robot.vision.MarkerInfo._fields, robot.vision.Marker._fields)
        print(issubclass(NoCameraPresent, Exception))
        R = Robot()
        print(R.zone, R.mode, R.arena, R.usbkey)
    """, duration=1)
    assert robot["status"] == "finished"
    assert prints(log, 0) == [
        str(sorted(["Robot", "NoCameraPresent", "OUTPUT", "INPUT", "INPUT_ANALOG", "INPUT_PULLUP",
                    "MARKER_ARENA", "MARKER_TOKEN", "TOKEN_NONE", "TOKEN_ORE", "TOKEN_GOLD",
                    "TOKEN_FOOLS_GOLD"])),
        "0 1 2 3",
        "arena token none ore gold fools-gold",
        "(463, 463) (1393, 1395)",
        "True",
        "('code', 'marker_type', 'token_type', 'offset', 'size') "
        "('info', 'timestamp', 'res', 'vertices', 'centre', 'orientation')",
        "True",
        "0 dev A None",
    ]


def test_our_robot_module_even_with_robot_py_beside(simulate):
    log, _ = simulate({"main.py": "import robot\nR = robot.Robot()\nprint(R.zone)\n"},
                      files={"robot.py": "raise SystemExit('the wrong robot module')\n"}, duration=1)
    assert prints(log, 0) == ["0"]


def test_zone_and_mode_from_match(simulate):
    src = "import robot\nR = robot.Robot()\nprint(R.zone, R.mode)\n"
    log, _ = simulate({"a.py": src, "b.py": src}, extra='mode = "comp"', duration=1,
                      robots='[[robots]]\nprogram = "a.py"\nzone = 3\n[[robots]]\nprogram = "b.py"\nzone = 1\n')
    assert prints(log, 3) == ["3 comp"] and prints(log, 1) == ["1 comp"]


def test_motors(simulate):
    log, robot = run_one(simulate, """
        import robot
        R = robot.Robot()
        R.motors[1] = 150
        R.motors[2] = -33.5
        print(R.motors[1], R.motors[2])
        R.motors[1] = 42
        print(R.motors[1])
        for bad in (0, 3, -1):
            try:
                R.motors[bad] = 10
            except IndexError:
                print("IndexError", bad)
        try:
            R.motors[1] = "fast"
        except TypeError:
            print("TypeError")
        R.motors.stop()
        print(R.motors[1], R.motors[2])
    """, duration=1)
    assert robot["status"] == "finished"
    # The library clamps to 100 and reads back what it stored: an int stays an int.
    assert prints(log, 0) == ["100 -33.5", "42", "IndexError 0", "IndexError 3", "IndexError -1",
                              "TypeError", "0 0"]
    assert [(e.data["index"], e.data["value"]) for e in events(log, "motor")] == [
        (1, 100), (2, -33.5), (1, 42), (1, 0), (2, 0)]


def test_servos(simulate):
    log, robot = run_one(simulate, """
        import robot
        R = robot.Robot()
        R.servos[1] = 100
        R.servos[4] = -20
        print(R.servos[1], R.servos[4], R.servos[2])
        try:
            R.servos[5] = 1
        except IndexError:
            print("IndexError")
        R.servos.off()
        print([R.servos[i] for i in (1, 2, 3, 4)])
    """, duration=1)
    # -20 / 100 is -1 in Python 2's integer division: the register moves a whole -125, -100 %.
    assert prints(log, 0) == ["100 -100 0", "IndexError", "[0, 0, 0, 0]"]
    assert [(e.data["index"], e.data["value"]) for e in events(log, "servo")] == [
        (1, 100), (4, -100), (1, 0), (4, 0)]


def test_gpio_rules(simulate):
    log, robot = run_one(simulate, """
        import robot
        from robot import OUTPUT, INPUT, INPUT_ANALOG, INPUT_PULLUP
        R = robot.Robot()
        print(len(R.gpio), R.gpio[0], R.gpio[1].mode)
        def attempt(what, fn):
            try:
                print(what, fn())
            except ValueError:
                print(what, "ValueError")
        pin = R.gpio[1]
        attempt("read none", lambda: pin.digital)
        pin.mode = OUTPUT
        pin.digital = True
        attempt("read output", lambda: pin.digital)
        attempt("analog output", lambda: pin.analog)
        pin.mode = INPUT
        attempt("digital input", lambda: pin.digital)
        attempt("analog input", lambda: pin.analog)
        def write():
            pin.digital = True
        attempt("write input", write)
        R.gpio[2].mode = INPUT_ANALOG
        attempt("analog analog", lambda: R.gpio[2].analog)
        attempt("digital analog", lambda: R.gpio[2].digital)
        R.gpio[3].mode = INPUT_PULLUP
        attempt("pullup", lambda: (R.gpio[3].digital, R.gpio[3].analog))
        R.gpio[4].mode = INPUT
        attempt("nothing connected", lambda: R.gpio[4].digital)
        R.gpio[4].mode = INPUT_PULLUP
        attempt("pulled up", lambda: R.gpio[4].digital)
        try:
            R.gpio[5]
        except IndexError:
            print("IndexError")
    """, duration=1, robots='[[robots]]\nprogram = "main.py"\n[robots.gpio.1]\ndigital = true\n'
                          '[robots.gpio.2]\nanalog = 2.5\n[robots.gpio.3]\ndigital = false\nanalog = 3.3\n')
    assert prints(log, 0) == [
        "5 None None", "read none ValueError", "read output ValueError", "analog output ValueError",
        "digital input True", "analog input ValueError", "write input ValueError",
        "analog analog 2.5", "digital analog ValueError", "pullup (False, 3.3)",
        "nothing connected False", "pulled up True", "IndexError",
    ]
    assert [e.data for e in events(log, "gpio_write")] == [{"pin": 1, "value": True}]


def test_second_robot_is_an_error(simulate):
    log, robot = run_one(simulate, "import robot\nR = robot.Robot()\nR2 = robot.Robot()\n", duration=1)
    assert robot["status"] == "crashed"
    assert robot["error"]["type"] == "RuntimeError" and robot["error"]["line"] == 3
    assert "one Robot" in robot["error"]["message"]


def test_setup_init_wait_start(simulate):
    log, robot = run_one(simulate, """
        import robot
        R = robot.Robot.setup()
        print(hasattr(R, "motors"), hasattr(R, "zone"), len(R.gpio))
        R.init(None)
        R.wait_start()
        print(R.zone, R.mode, R.arena)
        R.motors[1] = 20
        R.servos[1] = 100
        R.stop()
        print(R.motors[1], R.servos[1])
        R.off()
        print(R.servos[1])
    """, duration=1)
    # setup() makes the pins but not the boards, and the start signal brings the zone; stop()
    # zeroes the motors, and off() leaves the servos alone (it does nothing in the library).
    assert prints(log, 0) == ["False False 5", "0 dev A", "0 100", "100"]


def test_robot_outside_a_match():
    import pytest

    import robocon.robot

    with pytest.raises(RuntimeError, match="inside a robocon match"):
        robocon.robot.Robot()


def test_helper_modules_are_per_robot(simulate):
    counter = "count = 0\ndef bump():\n    global count\n    count += 1\n    return count\n"
    program = """
        import robot
        import counter
        from counter import bump
        R = robot.Robot()
        for _ in range(R.zone + 1):
            bump()
        print(counter.count)
    """
    log, _ = simulate({"p.py": program}, files={"counter.py": counter}, duration=1,
                      robots='[[robots]]\nprogram = "p.py"\n[[robots]]\nprogram = "p.py"\n'
                             '[[robots]]\nprogram = "p.py"\n')
    assert [prints(log, z) for z in range(3)] == [["1"], ["2"], ["3"]]


def test_two_programs_each_with_utils(simulate):
    log, _ = simulate(
        {"a/main.py": "import robot\nimport utils\nR = robot.Robot()\nprint(utils.NAME, utils.helper.X)\n",
         "b/main.py": "import robot\nfrom utils import NAME\nR = robot.Robot()\nprint(NAME)\n"},
        files={"a/utils.py": "import helper\nNAME = 'a'\n",
               "a/helper.py": "X = 1\n",
               "b/utils.py": "NAME = 'b'\n"},
        duration=1)
    assert prints(log, 0) == ["a 1"] and prints(log, 1) == ["b"]
    assert sorted(log.sources) == ["a/helper.py", "a/main.py", "a/utils.py", "b/main.py", "b/utils.py"]


def test_helper_package_and_relative_import(simulate):
    log, _ = simulate({"main.py": "import robot\nfrom tools import nav\nfrom tools.maths import sq\nprint(nav.go(), sq(3))\n"},
                      files={"tools/__init__.py": "", "tools/maths.py": "def sq(x):\n    return x * x\n",
                             "tools/nav.py": "from .maths import sq\ndef go():\n    return sq(4)\n"},
                      duration=1)
    assert prints(log, 0) == ["16 9"]
