"""The Green Giant board: GPIO pins, servo outputs and the 12 V rail, as the 2019 library drove them.

The arithmetic is the library's own, run as Python 2 ran it: a servo position is turned into
a PWM register value with integer division, clamped to the board's range and read back from
the register, so `R.servos[1] = 50` reads back 0 and a float raises TypeError.
"""

import numbers

from robocon.formats.records import EventKind as _EventKind

from ._engine import board_index, py2_div


def clamp(n, smallest, largest): return max(smallest, min(n, largest))


OUTPUT = 0b00
INPUT = 0b01
INPUT_ANALOG = 0b10
INPUT_PULLUP = 0b11

_MODE_NAMES = {OUTPUT: "OUTPUT", INPUT: "INPUT", INPUT_ANALOG: "INPUT_ANALOG", INPUT_PULLUP: "INPUT_PULLUP"}

# The PWM register: centre 374, +-125 per 100 %, and the board's limits +-224 round the centre.
_GG_PWM_CENTER = 374
_GG_PWM_PERCENT_HALF_RANGE = 125
_GG_PWM_HALF_RANGE = 224
_GG_PWM_MIN = _GG_PWM_CENTER - _GG_PWM_HALF_RANGE
_GG_PWM_MAX = _GG_PWM_CENTER + _GG_PWM_HALF_RANGE

_GG_VERSION = 2
_GG_FVR = 4.096          # volts: the ADC's fixed reference, the most an analog pin reads
_BATTERY = 12.0          # volts


def _byte(value):
    """What the I2C write accepted: an integer (bools are integers), as the 2019 boards did."""
    if not isinstance(value, numbers.Integral):
        raise TypeError("int expected instead of {}".format(type(value).__name__))
    return value


class GreenGiantInternal(object):
    """The board itself: the 12 V rail that powers the motor board, and the status LED."""

    def __init__(self, ctx):
        self._ctx = ctx

    def set_12v(self, on):
        self._ctx.set_motor_power(bool(on))

    def set_status_led(self, on):
        self._ctx.event(_EventKind.STATUS_LED, on=bool(on))

    def get_version(self):
        return _GG_VERSION

    def get_battery_voltage(self):
        return _BATTERY

    def get_fvr_reading(self):
        return _GG_FVR


class GreenGiantGPIOPin(object):
    """One GPIO pin: set `.mode`, then read or write `.digital` or read `.analog`.

    What an input reads comes from the robot config ([gpio.N]); with nothing connected an
    INPUT pin reads False and an INPUT_PULLUP pin True (the pull-up holds it high).
    """

    def __init__(self, ctx, index, adc_max):
        self._ctx = ctx
        self._index = index
        self._mode = None
        self._adc_max = adc_max

    @property
    def mode(self):
        return self._mode

    @mode.setter
    def mode(self, mode):
        # The library stored the mode before writing it to the board, whose write refused
        # anything but an integer: a refused mode is still what `.mode` reads back.
        self._mode = mode
        self._ctx.api()
        _byte(mode)
        self._ctx.event(_EventKind.GPIO_MODE, pin=self._index + 1, mode=_MODE_NAMES.get(mode, str(int(mode))))

    @property
    def digital(self):
        if self._mode != INPUT and self._mode != INPUT_PULLUP:
            raise ValueError("pin {}: digital read needs mode INPUT or INPUT_PULLUP (mode is {})".format(
                self._index + 1, self._mode_name()))
        self._ctx.api()
        level = self._ctx.config.gpio[self._index].digital
        if level is None:        # nothing connected
            return self._mode == INPUT_PULLUP
        return bool(level)

    @digital.setter
    def digital(self, value):
        if self._mode != OUTPUT:
            raise ValueError("pin {}: digital write needs mode OUTPUT (mode is {})".format(
                self._index + 1, self._mode_name()))
        level = int(value)
        self._ctx.api()
        self._ctx.event(_EventKind.GPIO_WRITE, pin=self._index + 1, value=bool(level))

    @property
    def analog(self):
        if self._mode != INPUT_ANALOG and self._mode != INPUT_PULLUP:
            raise ValueError("pin {}: analog read needs mode INPUT_ANALOG or INPUT_PULLUP (mode is {})".format(
                self._index + 1, self._mode_name()))
        self._ctx.api()
        return float(self._ctx.config.gpio[self._index].analog)

    def _mode_name(self):
        return _MODE_NAMES.get(self._mode, repr(self._mode))

    def __repr__(self):
        return "<GreenGiantGPIOPin {} mode={}>".format(self._index + 1, self._mode_name())


class GreenGiantPWM(object):
    """`R.servos[1..4]`: servo positions in percent, stored as the board's PWM register values."""

    def __init__(self, ctx):
        self._ctx = ctx
        self._registers = [_GG_PWM_CENTER] * 4

    def __getitem__(self, index):
        index = board_index(index, 1, 4, "servo index out of range: {index!r} (the servos are 1-4)")
        value = self._registers[index]
        self._ctx.api()
        return py2_div((value - _GG_PWM_CENTER) * 100, _GG_PWM_PERCENT_HALF_RANGE)

    def __setitem__(self, index, percent):
        index = board_index(index, 1, 4, "servo index out of range: {index!r} (the servos are 1-4)")
        self._registers[index]  # a float index fails here, as the library's list lookup did
        value = _GG_PWM_CENTER + (py2_div(percent, 100) * _GG_PWM_PERCENT_HALF_RANGE)
        value = clamp(value, _GG_PWM_MIN, _GG_PWM_MAX)
        low = value & 0xFF
        high = value >> 8
        self._ctx.api()
        self._registers[index] = low + (high << 8)
        self._ctx.set_servo(index + 1, py2_div((self._registers[index] - _GG_PWM_CENTER) * 100,
                                               _GG_PWM_PERCENT_HALF_RANGE))

    def off(self):
        for i in range(4):
            self.__setitem__(i + 1, 0)
