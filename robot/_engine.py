"""Where the library meets the simulator, and the Python 2 arithmetic the library relied on.

The boards and the camera of the 2019 library talk to hardware; here they talk to the robot's
context in the engine (its clock, motors, camera: robocon.robot.context.RobotContext), found
through the running coroutine.
"""

import numbers

from robocon.robot.context import current_context as _current_context


def context():
    """The context of the robot whose program is running now."""
    ctx = _current_context()
    if ctx is None:
        raise RuntimeError("the robot module only works inside a robocon match (robocon record my_robot.py)")
    return ctx


def py2_div(a, b):
    """`a / b` as Python 2 computed it: two integers divide with the result floored."""
    if isinstance(a, numbers.Integral) and isinstance(b, numbers.Integral):
        return a // b
    return a / b


def board_index(index, low, high, message):
    """The library's `if not (low <= index <= high): raise IndexError`, under Python 2's ordering
    (None sorts before numbers, numbers before every other type), then its `index -= 1`."""
    if isinstance(index, complex):
        raise TypeError("no ordering relation is defined for complex numbers")
    try:
        inside = low <= index <= high
    except TypeError:
        inside = False
    if not inside:
        raise IndexError(message.format(index=index))
    return index - 1


def event_number(value):
    """A number the library stored, as the match file logs it (JSON has no Fraction or Decimal)."""
    if type(value) is bool:
        return int(value)
    return value if type(value) in (int, float) else float(value)
