"""`RobotClient`: the client library of the 2019 student simulator (systemetric/robot-simulator),
for the programs written for it (SPEC 3, "Programs written for the seed's simulator").

That library spoke XML-RPC to the old simulator's server; here it is a thin layer over the robot
module, so those programs run unmodified: `Robot()` returns when the match starts, `R.sleep(s)`
sleeps in simulated time and returns True while the match runs (so `while R.sleep(1):` loops
until the end), `R.print(x)` prints str(x) to the robot's log, `R.see()` returns the markers of
SPEC section 4, `R.motors[1/2]` and `R.zone` are the robot's. The sandbox hands this module out for
`import RobotClient` (and `import RobotClient as robot`), like `robot`, even when the old
RobotClient.py sits beside the program.
"""

import sys
import time

from robocon.robot.vision import MARKER_ARENA, MARKER_TOKEN, TOKEN_FOOLS_GOLD, TOKEN_GOLD, TOKEN_NONE, TOKEN_ORE

__all__ = ["Robot", "MARKER_ARENA", "MARKER_TOKEN", "TOKEN_NONE", "TOKEN_ORE", "TOKEN_FOOLS_GOLD", "TOKEN_GOLD"]

# The resolutions the seed's see() accepted, in its order (its error message lists them).
RESOLUTIONS = ((640, 480), (1296, 736), (1296, 976), (1920, 1088), (1920, 1440))


class Robot:
    """The robot, as the seed simulator's programs know it."""

    def __init__(self):
        import robot    # in a match, this robot's own copy of the library (engine/isolation.py)

        self._robot = robot.Robot()
        self.motors = self._robot.motors
        self.servos = self._robot.servos
        self.gpio = self._robot.gpio
        self.zone = self._robot.zone

    def print(self, message):
        """Print str(message) to the robot's log."""
        sys.stdout.write(f"{message}\n")

    def sleep(self, seconds):
        """Sleep `seconds` of match time; True while the match runs (it ends the program after)."""
        time.sleep(seconds)
        return True

    def see(self, res=(640, 480)):
        """The markers the camera sees now (a list of robot.vision.Marker), as robot.Robot().see()."""
        if tuple(res) not in RESOLUTIONS:
            raise RuntimeError("Invalid resolution. Resolution must be one of (640, 480), (1296, 736), "
                               "(1296, 976), (1920, 1088), (1920, 1440)")
        return self._robot.see(res=tuple(res))

    def waitForStart(self):
        """Wait for the start: Robot() already returned at the start, so this returns at once."""
        return None
