"""Small driving helpers shared by the example robots: timed moves in percent power.

Each robot gets its own copy of this module, so the counters below are per robot.
"""

import time

moves = 0


def forward(R, seconds, power=60):
    """Drive straight for `seconds` (negative power reverses), then stop."""
    global moves
    moves += 1
    R.motors[1] = power
    R.motors[2] = power
    time.sleep(seconds)
    R.motors.stop()


def turn(R, seconds, power=40):
    """Spin on the spot: positive power turns right (clockwise seen from above)."""
    global moves
    moves += 1
    R.motors[1] = power
    R.motors[2] = -power
    time.sleep(seconds)
    R.motors.stop()
