"""What the `robot` module needs from the engine, and how it finds it.

`RobotContext` is the whole contract: the few attributes and calls the robot library uses. The
engine's robocon.engine.scheduler.RobotContext implements it; nothing else of the engine is
visible from here. `current_context()` is the one sanctioned lookup: the context of the robot
whose program is running, found through the running coroutine (a `ContextGreenlet`), or None
outside robot code (the engine, the command line). The patched `time`, `random`, `os` and
`sys` functions of robocon.engine.patches use it too.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

from greenlet import getcurrent, greenlet


class PinInputs(Protocol):
    """What a GPIO pin reads as an input (from the robot's config)."""

    digital: bool | None      # None: nothing connected
    analog: float             # volts


class RobotSettings(Protocol):
    """The part of a robot's config the library reads."""

    gpio: Sequence[PinInputs]  # pins 1-4


@runtime_checkable
class RobotContext(Protocol):
    """One robot as its program reaches it: its zone, the match mode, its boards, camera and
    event log, and its simulated clock (every call charges time)."""

    zone: int
    mode: str                 # "dev" or "comp"
    config: RobotSettings

    def api(self) -> None:
        """Charge the simulated cost of one robot API call."""

    def claim_robot(self) -> None:
        """Note that the program created its Robot; RuntimeError on a second one."""

    def set_motor(self, index: int, value: float) -> None:
        """Motor 1 (left) or 2 (right) to `value` percent, logged if it changed."""

    def set_motor_power(self, on: bool) -> None:
        """Switch the 12 V rail that powers the motors (R.stop() cuts it for the match)."""

    def set_servo(self, index: int, value: float) -> None:
        """Servo 1-4 to `value` percent, logged if it changed."""

    def event(self, kind: str, **fields: Any) -> None:
        """Log an event (a records.EventKind) at this robot's time."""

    def warn_once(self, key: str, message: str) -> None:
        """Tell the program's author, once per `key`, something the real robot did otherwise."""

    def see(self, res: tuple[int, int], **library: Any) -> tuple[list, dict]:
        """Capture now and return (markers, stats times) once the camera's latency has passed;
        `library` says how the robot's library reads the picture (engine.vision.capture)."""


class ContextGreenlet(greenlet):
    """A greenlet that carries its robot's context (the engine runs each program in one)."""

    def __init__(self, run, parent: greenlet, context: RobotContext):
        super().__init__(run, parent)
        self.robocon_context = context


def current_context() -> RobotContext | None:
    """The context of the robot whose code is running now, or None outside robot code."""
    return getattr(getcurrent(), "robocon_context", None)
