"""Driving by time: turn on the spot, drive straight, or drive along a curve.

The robot has no wheel encoders, so every move is "set the motor powers, sleep, stop". That
only works if we know how fast the robot really goes, and no two motors are quite the same:
one wheel turning 5 % faster than the other turns the robot by 22 degrees over a 2 m drive,
which ends almost 40 cm off to one side. So the Wheels keep three corrections, learnt from where the camera says we ended up:

- `trim`: how much more power the left wheel needs than the right to drive straight;
- `speed`: how many metres per second we really drive at 100 % power;
- `turn_rate`: how many degrees per second we really turn at TURN_POWER.

Angles are degrees, anticlockwise (to the left) positive, as in arena_map.
"""

import math
import time

FULL_SPEED = 0.5      # m/s at 100 % power (the 2019 minibot)
AXLE = 0.26           # metres between the wheels
DRIVE_POWER = 90      # percent, for driving about (0.45 m/s)
PUSH_POWER = 60       # percent, for pushing a token (0.3 m/s): gentler, so that it stays in front
TURN_POWER = 40       # percent, for turning on the spot
SETTLE = 0.1          # seconds to wait after stopping so that the camera picture is sharp
LEARN_TURN = 0.25     # how far one turn moves our estimate of the turn rate


def clamp(value, low, high):
    return max(low, min(high, value))


class Wheels:
    """The robot's two driven wheels: R.motors[1] is the left one, R.motors[2] the right."""

    def __init__(self, R):
        self.R = R
        self.trim = 0.0
        self.speed = FULL_SPEED
        # Spinning on the spot, each wheel runs round a circle of diameter AXLE.
        self.turn_rate = math.degrees(2 * FULL_SPEED * TURN_POWER / 100 / AXLE)

    def set_powers(self, left, right):
        """Set both motors at once, correcting for the difference between them."""
        self.R.motors[1] = clamp(left * (1 + self.trim), -100, 100)
        self.R.motors[2] = clamp(right * (1 - self.trim), -100, 100)

    def stop(self):
        """Stop, and wait until the robot is still (a moving camera sees only blur)."""
        self.R.motors.stop()
        time.sleep(SETTLE)

    def turn(self, degrees):
        """Turn on the spot by `degrees` (positive = anticlockwise, to the left)."""
        seconds = abs(degrees) / self.turn_rate
        if seconds < 0.02:
            return
        power = TURN_POWER if degrees > 0 else -TURN_POWER
        self.set_powers(-power, power)
        time.sleep(seconds)
        self.stop()

    def forward(self, metres, power=DRIVE_POWER):
        """Drive straight for `metres` (negative = backwards)."""
        self.arc(metres, 0.0, power)

    def arc(self, metres, curvature, power=PUSH_POWER):
        """Drive `metres` along a circle of radius 1 / curvature, curving left if curvature is
        positive (0 = straight on; negative metres = backwards)."""
        seconds = abs(metres) / (self.speed * power / 100)
        if seconds < 0.02:
            return
        if metres < 0:
            power = -power
        # On a curve the outer wheel runs further than the inner one, in proportion to its radius.
        left = power * (1 - curvature * AXLE / 2)
        right = power * (1 + curvature * AXLE / 2)
        self.set_powers(left, right)
        time.sleep(seconds)
        self.stop()

    def learn_drift(self, heading_change, metres):
        """Correct `trim` after driving straight for `metres` turned the robot by
        `heading_change` degrees (left positive) when it should not have turned at all.

        A right wheel that is faster than the left one by a fraction f of the speed turns the
        robot left by f * metres / AXLE radians. We give half of f to the left wheel and take
        half of it off the right one.
        """
        if abs(metres) < 0.2:
            return
        fraction = math.radians(heading_change) * AXLE / abs(metres)
        self.trim = clamp(self.trim + fraction / 2, -0.15, 0.15)

    def learn_speed(self, asked, got):
        """Correct `speed` after asking to drive `asked` metres (at any power) took us `got`."""
        if abs(asked) < 0.2:
            return
        self.speed *= clamp(got / asked, 0.8, 1.25)

    def learn_turn(self, asked, got):
        """Correct `turn_rate` after asking to turn by `asked` degrees turned us by `got`.

        The camera's headings wobble by a degree or so, and a turn that bumps into something
        falls short: so a turn far off what we asked teaches nothing, and any other moves our
        estimate only a quarter of the way."""
        if abs(asked) < 20 or got * asked <= 0:
            return
        ratio = got / asked
        if 0.8 <= ratio <= 1.25:
            self.turn_rate *= ratio ** LEARN_TURN
