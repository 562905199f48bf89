"""The 2019 library's `Robot`: boards, camera and the start signal, as the library behaved.

Kept from the library, because a program can tell: `R.init(bus)` raises AlreadyInitialised the
second time; R.zone, R.mode and R.arena exist once the start signal has come; `R.stop()`
cuts the 12 V rail, so the motors stay dead for the rest of the match; `R.off()` does
nothing (it loops over the motor board, which iterates as empty); `see()` before `init()`
raises NoCameraPresent. One deliberate difference: a second `Robot()` is an error.
"""

import logging
import sys
import time

from robocon.formats.records import EventKind as _EventKind
from robocon.formats.units import CAMERA_RESOLUTION as _CAMERA_RESOLUTION

from . import vision
from ._engine import context as _context
from .cytron import CytronBoard
from .greengiant import GreenGiantGPIOPin, GreenGiantInternal, GreenGiantPWM

logger = logging.getLogger("sr.robot")

# The FIFO the 2019 competition software (shepherd) started programs with; the start
# information it carried (zone, mode, arena) comes from the match.
START_FIFO = "/tmp/shepherd-fifo-robocon"
ADC_MAX = 4.096     # volts: the Green Giant's fixed voltage reference
_BUS = 1            # the I2C bus the boards were on (SMBus(1))


def setup_logging():
    """Apply default settings for logging"""
    # (We do this by default so that our users
    # don't have to worry about logging normally)

    logger.setLevel(logging.INFO)

    h = logging.StreamHandler(sys.stdout)
    h.setLevel(logging.INFO)

    fmt = logging.Formatter("%(message)s")
    h.setFormatter(fmt)

    logger.addHandler(h)


class NoCameraPresent(Exception):
    """Camera not connected."""

    def __str__(self):
        return "No camera found."


class AlreadyInitialised(Exception):
    """The robot has been initialised twice"""

    def __str__(self):
        return "Robot object can only be initialised once."


class UnavailableAfterInit(Exception):
    """The called function is unavailable after init()"""

    def __str__(self):
        return "The called function is unavailable after init()"


def pre_init(f):
    """Decorator for functions that may only be called before init()"""

    def g(self, *args, **kw):
        if self._initialised:
            raise UnavailableAfterInit()

        return f(self, *args, **kw)

    return g


class Robot(object):
    """The robot. `Robot()` initialises the boards and returns when the match starts.

    `Robot.setup()` creates it without initialising: call `R.init(bus)` and `R.wait_start()`.
    """

    def __init__(self,
                 quiet=False,
                 init=True,
                 config_logging=True,
                 use_usb_camera=False):
        ctx = _context()
        ctx.api()
        ctx.claim_robot()
        if config_logging:
            setup_logging()

        self._ctx = ctx
        self._use_usb_camera = use_usb_camera
        self._initialised = False
        self._quiet = quiet
        self._warnings = []

        # What the competition software passed on the command line.
        self.usbkey = None
        self.startfifo = START_FIFO

        self._internal = GreenGiantInternal(ctx)
        self._internal.set_12v(True)

        self.gpio = [None]
        for i in range(4):
            self.gpio.append(GreenGiantGPIOPin(ctx, i, ADC_MAX))

        if init:
            self._init(_BUS)
            self._start_pressed = False
            self._wait_start()

    def stop(self):
        """Stop the motors and cut the 12 V rail: they stay unpowered for the rest of the match."""
        self.motors.stop()
        self._internal.set_12v(False)

    @classmethod
    def setup(cls, quiet=False, config_logging=True, use_usb_camera=False):
        """Create the Robot without initialising it (call init(bus) and wait_start() yourself)."""
        if config_logging:
            setup_logging()

        logger.debug("Robot.setup( quiet = %s )", str(quiet))
        return cls(init=False,
                   quiet=quiet,
                   # Logging is already configured
                   config_logging=False,
                   use_usb_camera=use_usb_camera)

    def init(self, bus):
        """Initialise the motor board, the servos and the camera (once)."""
        self._ctx.api()
        self._init(bus)

    def _init(self, bus):
        if self._initialised:
            raise AlreadyInitialised()
        self.motors = CytronBoard(self._ctx)
        self.servos = GreenGiantPWM(self._ctx)
        camera = "/dev/video0" if self._use_usb_camera else None
        self.vision = vision.Vision(camera, "/home/pi/libkoki/lib")
        self._initialised = True

    def off(self):
        """Turns motors off -- as the library wrote it, which loops over the motor board; that
        iterates as empty, so this does nothing."""
        self._ctx.api()
        for motor in self.motors:
            motor.off()

    def wait_start_blink(self):
        """Blink the status LED until the start signal; robots start with the match."""
        self._ctx.api()
        v = False
        while not self._start_pressed:
            time.sleep(0.2)
            self._internal.set_status_led(v)
            v = not v
        self._internal.set_status_led(True)

    def wait_start(self):
        """Wait for the start signal: robot programs start with the match, so this returns at once
        and sets R.zone, R.mode and R.arena."""
        self._ctx.api()
        self._wait_start()

    def _wait_start(self):
        self._start_pressed = True
        ctx = self._ctx
        for prop, value in (("zone", ctx.zone), ("mode", ctx.mode), ("arena", "A")):
            setattr(self, prop, value)
        ctx.event(_EventKind.WAIT_START)

    def see(self, res=_CAMERA_RESOLUTION, stats=False, save=True):
        """Take a picture and return the markers in it (a list of `robot.vision.Marker`).

        The picture is taken when see() is called; it returns after the camera's latency, so
        simulated time passes meanwhile. With stats=True it returns (markers, times), times
        having the keys "cam", "manipulation" and "find_markers" in seconds.
        """
        if not hasattr(self, "vision"):
            raise NoCameraPresent()

        return self.vision.see(res=res,
                               mode=self.mode,
                               arena=self.arena,
                               stats=stats,
                               save=save,
                               zone=self.zone)
