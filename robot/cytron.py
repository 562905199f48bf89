"""The Cytron motor board: `R.motors[1]` (left) and `R.motors[2]` (right), as the 2019 library drove it.

The library kept a direction and a magnitude per motor and read them back, so a value reads
back with the type it was given (an int stays an int), `True` counts as 1, -0.0 reads 0 and
NaN reads 0 (it compares unequal to its own absolute value and is then clamped away).
"""

from ._engine import board_index, py2_div
from .greengiant import clamp

_LOW, _HIGH = 0, 1


class CytronBoard(object):
    def __init__(self, ctx):
        self._ctx = ctx
        self._dir_value = [_LOW, _LOW]
        self._pwm_value = [0, 0]

    def __getitem__(self, index):
        index = board_index(index, 1, 2, "motor index out of range: {index!r} (the motors are 1 (left) and 2 (right))")
        value = self._pwm_value[index]
        self._ctx.api()
        if self._dir_value[index] == _HIGH:
            value = -value
        return value

    def __setitem__(self, index, percent):
        index = board_index(index, 1, 2, "motor index out of range: {index!r} (the motors are 1 (left) and 2 (right))")
        self._pwm_value[index]  # a float index fails here, as the library's list lookup did
        max_value = 100

        abs_value = abs(percent)
        direction = _LOW if abs_value == percent else _HIGH

        value = py2_div(abs_value * max_value, 100)
        value = clamp(value, 0, max_value)

        self._ctx.api()
        self._dir_value[index] = direction
        self._pwm_value[index] = value
        self._ctx.set_motor(index + 1, -value if direction == _HIGH else value)

    def stop(self):
        self._ctx.api()
        for i in range(2):
            self._pwm_value[i] = 0
            self._ctx.set_motor(i + 1, 0)
