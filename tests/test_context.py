"""The contract between the robot module and the engine (robot/context.py), and the patches'
guard against nesting."""

import random
import re
import time
from pathlib import Path

import pytest

import robocon
from robocon.engine.patches import patched
from robocon.engine.scheduler import Costs, RobotContext as EngineContext
from robocon.robot import context

ROOT = Path(robocon.__file__).resolve().parent.parent


def _protocol_members():
    return {name for name in dir(context.RobotContext) if not name.startswith("_")} | set(
        context.RobotContext.__annotations__)


def test_the_engines_context_is_a_robot_context():
    ctx = EngineContext(0, "p.py", None, "dev", Costs(2, 10, 50, 20, 1000), random.Random(0), None, None)
    assert isinstance(ctx, context.RobotContext)


def test_the_robot_module_uses_only_the_contract():
    # Every attribute the library reads from its context is one the protocol names.
    used = set()
    for path in (ROOT / "robot").glob("*.py"):
        used |= set(re.findall(r"\b_?ctx\.(\w+)", path.read_text()))
    assert used and used <= _protocol_members(), used - _protocol_members()


def test_current_context_is_the_one_lookup():
    # The greenlet attribute that carries a robot's context is named in robot/context.py only.
    named = [p.relative_to(ROOT).as_posix() for folder in ("engine", "robot", "formats", "viewer", "robocon")
             for p in (ROOT / folder).glob("*.py") if "robocon_context" in p.read_text()]
    assert named == ["robot/context.py"]
    assert context.current_context() is None  # not inside robot code


def test_patched_refuses_to_nest_and_restores():
    real_time = time.time
    with patched():
        assert time.time is not real_time
        with pytest.raises(RuntimeError, match="one match runs at a time"):
            with patched():
                pass
        assert time.time is not real_time  # the refused call changed nothing
    assert time.time is real_time
    with patched():  # and it can be entered again once left
        pass
    assert time.time is real_time
