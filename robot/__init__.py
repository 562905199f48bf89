"""The `robot` module as robot programs see it: the 2019 Hills Road RoboCon library, simulated.

During a match the engine installs this module as `robot` in `sys.modules`, so that
`import robot` and `from robot import *` in an unmodified program find it. Every call finds
its robot through the running coroutine (the one sanctioned lookup), so four programs can
share the one module.

Inside: this file is the library (Robot, motors, servos, GPIO); vision.py its marker types and
camera tables; context.py what it needs from the engine (the RobotContext protocol) and how it
finds it; client.py `RobotClient`, the 2019 student simulator's library, over this one. It imports
robocon.formats and nothing of the engine.
"""

import math

from robocon.formats.records import EventKind as _EventKind
from robocon.formats.units import CAMERA_RESOLUTION as _CAMERA_RESOLUTION
from robocon.robot import vision
from robocon.robot.context import current_context as _current_context
from robocon.robot.vision import (
    MARKER_ARENA,
    MARKER_TOKEN,
    TOKEN_FOOLS_GOLD,
    TOKEN_GOLD,
    TOKEN_NONE,
    TOKEN_ORE,
)

__all__ = [
    "Robot",
    "NoCameraPresent",
    "OUTPUT",
    "INPUT",
    "INPUT_ANALOG",
    "INPUT_PULLUP",
    "MARKER_ARENA",
    "MARKER_TOKEN",
    "TOKEN_NONE",
    "TOKEN_ORE",
    "TOKEN_GOLD",
    "TOKEN_FOOLS_GOLD",
]

OUTPUT = 0
INPUT = 1
INPUT_ANALOG = 2
INPUT_PULLUP = 3

_PIN_MODES = {OUTPUT: "OUTPUT", INPUT: "INPUT", INPUT_ANALOG: "INPUT_ANALOG", INPUT_PULLUP: "INPUT_PULLUP"}
SERVO_LIMIT = 179.0


class NoCameraPresent(Exception):
    """Raised by the real library when no camera is connected (never in the simulator)."""

    def __str__(self):
        return "No camera found."


def _context():
    ctx = _current_context()
    if ctx is None:
        raise RuntimeError("the robot module only works inside a robocon match (robocon record my_robot.py)")
    return ctx


def _percent(value, what):
    """A number as float; bools and non-numbers are refused, like the real boards."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{what} must be a number, not {type(value).__name__}")
    value = float(value)
    if math.isnan(value):
        raise ValueError(f"{what} must be a number, not NaN")
    return value


class MotorList:
    """`R.motors[1]` is the left wheel and `R.motors[2]` the right, in percent -100..100."""

    def __init__(self, ctx):
        self._ctx = ctx

    def _check(self, index):
        if index not in (1, 2) or isinstance(index, bool):
            raise IndexError(f"motor index out of range: {index!r} (the motors are 1 (left) and 2 (right))")

    def __getitem__(self, index):
        self._check(index)
        self._ctx.api()
        return self._ctx.motors[index - 1]

    def __setitem__(self, index, value):
        self._check(index)
        value = min(100.0, max(-100.0, _percent(value, "motor power")))
        self._ctx.api()
        self._ctx.set_motor(index, value)

    def __len__(self):
        return 2

    def stop(self):
        """Set both motors to 0."""
        self._ctx.api()
        self._ctx.set_motor(1, 0.0)
        self._ctx.set_motor(2, 0.0)

    def __repr__(self):
        return f"<Motors left={self._ctx.motors[0]} right={self._ctx.motors[1]}>"


class ServoList:
    """`R.servos[1..4]`: positions in percent; stored, readable and logged (no simulated effect)."""

    def __init__(self, ctx):
        self._ctx = ctx

    def _check(self, index):
        if index not in (1, 2, 3, 4) or isinstance(index, bool):
            raise IndexError(f"servo index out of range: {index!r} (the servos are 1-4)")

    def __getitem__(self, index):
        self._check(index)
        self._ctx.api()
        return self._ctx.servos[index - 1]

    def __setitem__(self, index, value):
        self._check(index)
        value = _percent(value, "servo position")
        if not -SERVO_LIMIT <= value <= SERVO_LIMIT:
            raise ValueError(f"servo position {value} out of range -{SERVO_LIMIT:g}..{SERVO_LIMIT:g}")
        self._ctx.api()
        self._ctx.set_servo(index, value)

    def __len__(self):
        return 4

    def off(self):
        """Turn every servo off (position 0)."""
        self._ctx.api()
        for index in (1, 2, 3, 4):
            self._ctx.set_servo(index, 0.0)


class GPIOPin:
    """One GPIO pin: set `.mode`, then read or write `.digital` or read `.analog`."""

    def __init__(self, ctx, number):
        self._ctx = ctx
        self._number = number
        self._mode = None
        self._output = False

    @property
    def mode(self):
        return self._mode

    @mode.setter
    def mode(self, value):
        if isinstance(value, bool) or value not in _PIN_MODES:
            raise ValueError(f"invalid pin mode {value!r}; use OUTPUT, INPUT, INPUT_ANALOG or INPUT_PULLUP")
        self._ctx.api()
        self._mode = value
        self._ctx.event(_EventKind.GPIO_MODE, pin=self._number, mode=_PIN_MODES[value])

    @property
    def digital(self):
        if self._mode not in (INPUT, INPUT_PULLUP):
            raise ValueError(f"pin {self._number}: digital read needs mode INPUT or INPUT_PULLUP (mode is {self._mode_name()})")
        self._ctx.api()
        return self._ctx.config.gpio[self._number - 1].digital

    @digital.setter
    def digital(self, value):
        if self._mode != OUTPUT:
            raise ValueError(f"pin {self._number}: digital write needs mode OUTPUT (mode is {self._mode_name()})")
        self._ctx.api()
        self._output = bool(value)
        self._ctx.event(_EventKind.GPIO_WRITE, pin=self._number, value=self._output)

    @property
    def analog(self):
        if self._mode not in (INPUT_ANALOG, INPUT_PULLUP):
            raise ValueError(f"pin {self._number}: analog read needs mode INPUT_ANALOG or INPUT_PULLUP (mode is {self._mode_name()})")
        self._ctx.api()
        return self._ctx.config.gpio[self._number - 1].analog

    def _mode_name(self):
        return _PIN_MODES.get(self._mode, "None")

    def __repr__(self):
        return f"<GPIO pin {self._number} mode={self._mode_name()}>"


class Robot:
    """The robot. `Robot()` initialises the hardware and returns when the match starts.

    `Robot.setup()` creates it without initialising; call `R.init()` and `R.wait_start()` then.
    A program creates one Robot.
    """

    def __init__(self, quiet=False, init=True, config_logging=True, use_usb_camera=False):
        ctx = _context()
        ctx.api()
        ctx.claim_robot()
        self._ctx = ctx
        self._quiet = quiet
        self._use_usb_camera = use_usb_camera
        self._initialised = False
        self._started = False
        self.zone = ctx.zone
        self.mode = ctx.mode
        self.arena = "A"
        self.usbkey = None
        if init:
            self._init()
            self._wait_start()

    @classmethod
    def setup(cls, quiet=False, config_logging=True, use_usb_camera=False):
        """Create the Robot without initialising it (call init() and wait_start() yourself)."""
        return cls(quiet=quiet, init=False, config_logging=config_logging, use_usb_camera=use_usb_camera)

    def init(self):
        """Initialise the boards: motors, servos and GPIO become available."""
        self._ctx.api()
        self._init()

    def _init(self):
        if self._initialised:
            return
        self.motors = MotorList(self._ctx)
        self.servos = ServoList(self._ctx)
        self.gpio = [None] + [GPIOPin(self._ctx, n) for n in (1, 2, 3, 4)]
        self._initialised = True

    def wait_start(self):
        """Wait for the start signal. Robot programs start with the match, so this returns at once."""
        self._ctx.api()
        self._wait_start()

    def _wait_start(self):
        if not self._initialised:
            raise RuntimeError("call R.init() before R.wait_start()")
        if not self._started:
            self._started = True
            self._ctx.event(_EventKind.WAIT_START)

    def see(self, res=_CAMERA_RESOLUTION, stats=False, save=True):
        """Take a picture and return the markers in it (a list of `robot.vision.Marker`).

        The picture is taken when see() is called; it returns after the camera's latency, so
        simulated time passes meanwhile. With stats=True it returns (markers, times), times
        having the keys "cam", "manipulation" and "find_markers" in seconds.
        """
        ctx = self._ctx
        tables = ctx.robot_vision
        table = tables.usbcamera_focal_lengths if self._use_usb_camera else tables.picamera_focal_lengths
        try:
            key = tuple(res)
            known = key in table
        except TypeError:
            known = False
        if not known:
            raise ValueError("Invalid resolution: {}".format(res))
        markers, times = ctx.see(key, table)
        return (markers, times) if stats else markers

    def stop(self):
        """Stop the motors."""
        self._ctx.api()
        self._ctx.set_motor(1, 0.0)
        self._ctx.set_motor(2, 0.0)

    def off(self):
        """Stop the motors and turn the servos off."""
        self._ctx.api()
        self._ctx.set_motor(1, 0.0)
        self._ctx.set_motor(2, 0.0)
        for index in (1, 2, 3, 4):
            self._ctx.set_servo(index, 0.0)
