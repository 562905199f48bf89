"""The `robot` module as robot programs see it: the 2019 Hills Road RoboCon library, simulated.

During a match every robot gets its own fresh copy of this package as `robot` (so no robot
can change another's), whatever sits beside its program (engine/isolation.py).

Inside, the library's own modules as it shipped in 2019: wrapper the Robot (boards, camera,
start signal); cytron the motor board; greengiant the GPIO pins, the servos and the 12 V
rail; vision the camera, the marker types and the library's tables; log its logger. Besides:
client `RobotClient`, the 2019 student simulator's library, over this one; context what the
library needs from the engine (the RobotContext protocol) and how it finds it; _engine the
lookup with the library's errors, and Python 2's arithmetic the library relied on. It imports
robocon.formats and nothing of the engine.
"""

# This log import configures our logging for us, but we don't want to
# provide it as part of this package.
from . import log as _log

from .wrapper import Robot, NoCameraPresent
from .greengiant import OUTPUT, INPUT, INPUT_ANALOG, INPUT_PULLUP
from .vision import MARKER_ARENA, MARKER_TOKEN, TOKEN_NONE, TOKEN_ORE, TOKEN_GOLD, TOKEN_FOOLS_GOLD

__all__ = ["Robot", "NoCameraPresent", "OUTPUT", "INPUT", "INPUT_ANALOG", "INPUT_PULLUP", "MARKER_ARENA",
           "MARKER_TOKEN", "TOKEN_NONE", "TOKEN_ORE", "TOKEN_GOLD", "TOKEN_FOOLS_GOLD"]
