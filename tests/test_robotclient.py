"""Programs written for the 2019 student simulator run unmodified (SPEC 3, "Programs written for
the seed's simulator"; issue 9): `import RobotClient` gives the simulator's module, even with the
old XML-RPC RobotClient.py and its vector3.py beside the program."""

from conftest import events, prints

# Stand-ins for the seed's own files: they spoke XML-RPC to the old simulator and die without it.
OLD_CLIENT = """\
import argparse
import xmlrpc.client
from vector3 import *
raise OSError("unsupported XML-RPC protocol")
"""
OLD_VECTOR3 = "import math\nclass Vector3:\n    pass\n"

SEED_STYLE = """\
import RobotClient as robot

R = robot.Robot()
R.print("zone " + str(R.zone))
markers = R.see()
R.print(len(markers))
for marker in markers:
    R.print("%d %s %s %.3f %.3f" % (marker.info.code, marker.info.marker_type, marker.info.token_type,
                                   marker.dist, marker.rot_y))
R.motors[1] = 50
R.motors[2] = 50
n = 0
while R.sleep(1):
    n += 1
    R.print(n)
"""
ROBOT_STYLE = """\
import sys, time
import robot

R = robot.Robot()
sys.stdout.write("zone " + str(R.zone) + "\\n")
markers = R.see()
sys.stdout.write(str(len(markers)) + "\\n")
for marker in markers:
    sys.stdout.write("%d %s %s %.3f %.3f\\n" % (marker.info.code, marker.info.marker_type, marker.info.token_type,
                                               marker.dist, marker.rot_y))
R.motors[1] = 50
R.motors[2] = 50
n = 0
while True:
    time.sleep(1)
    n += 1
    sys.stdout.write(str(n) + "\\n")
"""


def test_a_seed_simulator_program_drives_and_sees_as_a_robot_program_does(simulate):
    files = {"RobotClient.py": OLD_CLIENT, "vector3.py": OLD_VECTOR3}
    seed, _ = simulate({"main.py": SEED_STYLE}, files=files, duration=3)
    ours, _ = simulate({"main.py": ROBOT_STYLE}, duration=3)
    lines = prints(seed, 0)
    # see() takes 0.64 s; the loop then prints after 1.64 s and 2.64 s, and the match ends at 3 s.
    assert lines[0] == "zone 0" and lines[-2:] == ["1", "2"]
    assert int(lines[1]) == len(lines) - 4 > 0           # it sees markers, one line each
    assert all(line.split()[1] in ("arena", "token") for line in lines[2:-2])
    # The very markers, motor writes and log of a robot-module program doing the same things.
    assert lines == prints(ours, 0)
    assert seed.sees == ours.sees
    assert [(e.t_ns, e.data) for e in events(seed, "motor")] == [(e.t_ns, e.data) for e in events(ours, "motor")]
    assert "RobotClient.py" not in seed.sources and "vector3.py" not in seed.sources
    assert (seed.poses[-1][0] != seed.poses[0][0]).any()  # it drove


def test_robot_client_as_imported_and_its_checks(simulate):
    program = """\
    import RobotClient
    R = RobotClient.Robot()
    print(R.waitForStart(), R.sleep(0.5), RobotClient.MARKER_TOKEN, RobotClient.TOKEN_GOLD)
    try:
        R.see((100, 100))
    except RuntimeError as e:
        print(e)
    import time
    print(round(time.time() - 1552730400, 3))
    """
    log, _ = simulate({"p.py": program}, files={"RobotClient.py": OLD_CLIENT}, duration=2)
    assert prints(log, 0) == [
        "None True token gold",
        "Invalid resolution. Resolution must be one of (640, 480), (1296, 736), (1296, 976), (1920, 1088), "
        "(1920, 1440)",
        "0.5",
    ]
