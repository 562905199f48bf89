"""Shared helpers: write robot programs and a match file into a temporary folder, run it."""

import json
import os
import signal
import sys
import tempfile
import textwrap
from pathlib import Path

# Some machines turn Python's bytecode cache off (PYTHONDONTWRITEBYTECODE, as these build machines
# do). The suite starts about a thousand Python processes, and each would then compile robocon's
# modules again from source: the tests keep Python's default, a cache beside the sources.
sys.dont_write_bytecode = False
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)

import pytest
from mcap.reader import make_reader

from robocon.engine.config import load_match
from robocon.engine.match import run_match
from robocon.formats.reader import read_match

# `robocon record` remembers the files it finished, so that `verify` runs them without asking
# (robocon.consent): the tests keep their own list, never the user's.
os.environ["ROBOCON_STATE_DIR"] = tempfile.mkdtemp(prefix="robocon-test-state-")

# A shell starts a background job (`pytest &`) with Ctrl-C ignored, and every process it starts
# inherits that: the tests that press Ctrl-C need it as a terminal delivers it.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


# The longest tests, whose code paths the rest of the suite also takes at any dependency version:
# `pytest -m "not heavy"` leaves them out (.ci/run's second run, at the lowest allowed versions).
HEAVY = (
    "test_viewer_browser_story.py::",
    "test_export_firefox.py::",
    "test_wheel.py::",
    "test_verify.py::test_hostile_inputs_never_crash_verify",
    "test_formats.py::test_truncated_at_every_offset",
    "test_hostile_files.py::test_mutated_values_through_verify",
    "test_hostile_files.py::test_mutated_values_give_exit_0_or_2_and_never_a_traceback",
    "test_hostile_files.py::test_many_empty_records_are_over_budget",
    "test_config.py::test_random_documents_only_raise_config_error",
)


def pytest_configure(config):
    config.addinivalue_line("markers", "heavy: a long test that .ci/run's lowest-versions run leaves out")


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.nodeid.removeprefix("tests/").startswith(HEAVY):
            item.add_marker(pytest.mark.heavy)
    # The longest tests first (a stable sort keeps the order otherwise): with the tests spread
    # over processes (pytest-xdist, `-n`), none of them then starts last and keeps one process
    # busy after the others are done.
    items.sort(key=lambda item: item.get_closest_marker("heavy") is None)


# The standard layout of SPEC 2, transcribed by hand: token code -> (x, y).
STANDARD = {
    32: (-0.75, 0.75), 33: (0, 0.75), 34: (0.75, 0.75),
    35: (-0.75, 0), 36: (0, 0), 37: (0.75, 0),
    38: (-0.75, -0.75), 39: (0, -0.75), 40: (0.75, -0.75),
    42: (1.625, 0), 43: (0.75, 1.625), 44: (0.75, -1.625),
    45: (-1.625, -0.75), 46: (1.625, -0.75), 47: (0, -1.625),
    48: (-1.625, 0), 49: (-0.75, 1.625), 50: (-0.75, -1.625),
    51: (-1.625, 0.75), 52: (1.625, 0.75), 53: (0, 1.625),
}


def write_match(folder: Path, programs: dict, *, files=None, duration=5, seed=0, extra="", robots=None):
    """Write `programs` ({"name.py": source}) and a match.toml giving one robot to each program
    in zone order (or the [[robots]] TOML in `robots`); return the match file's path."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, source in {**programs, **(files or {})}.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(source))
    if robots is None:
        robots = "".join(f'[[robots]]\nprogram = "{name}"\n\n' for name in programs)
    text = f"seed = {seed}\nduration = {duration}\n{textwrap.dedent(extra)}\n{textwrap.dedent(robots)}"
    (folder / "match.toml").write_text(text)
    return folder / "match.toml"


@pytest.fixture
def simulate(tmp_path):
    """simulate({"a.py": src, ...}, duration=..) -> (MatchLog, Recording)."""
    counter = iter(range(1000))

    def run(programs, **kwargs):
        folder = tmp_path / f"m{next(counter)}"
        match_path = write_match(folder, programs, **kwargs)
        outcome = run_match(load_match(match_path), folder / "match.mcap")
        return read_match(outcome.path), outcome

    return run


def prints(log, zone):
    """The text of every line robot `zone` printed to stdout."""
    return [line.text for line in log.logs if line.zone == zone and line.stream == "stdout"]


def events(log, kind, zone=None):
    return [e for e in log.events if e.kind == kind and (zone is None or e.zone == zone)]


def json_records(path, topic):
    """The JSON messages on `topic` exactly as the file holds them (no reader in between)."""
    with open(path, "rb") as f:
        return [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=[topic])]


def see_records(log):
    """The see() records of a match as (log time, the JSON object on disk)."""
    return [(r.t_capture, r.to_json()) for r in log.sees]


@pytest.fixture(scope="session")
def demo_mcap(tmp_path_factory):
    """The bundled demo match as `robocon record` writes it (seed 0, 180 s), recorded once."""
    from robocon import examples

    outcome = run_match(load_match(examples.path("demo.toml")), tmp_path_factory.mktemp("demo") / "demo.mcap")
    return Path(outcome.path)


def box_at(x, y, theta, length, width):
    """The footprint corners (4, 2) of one box, by the one rule (arena.box_corners)."""
    from robocon.engine.arena import box_corners

    return box_corners([(x, y, theta)], length, width)[0]


def fully_inside(corners, rect):
    """Whether a footprint lies fully in a rectangle, as scoring decides it for a token."""
    from robocon.engine.scoring import TokenState, zones_holding

    return zones_holding([TokenState(0, corners)], [rect] * 4) == [0]


def overlaps(corners, rect):
    """Whether a footprint shares a point with a rectangle, as scoring decides it for a robot."""
    from robocon.engine.scoring import outside_zone

    return not outside_zone(corners, rect)


def decode_poses(payload):
    """(step, keyframe, records) of one /robocon/poses message (the reader decodes them in bulk)."""
    import numpy as np

    from robocon.formats import schema as S

    step, keyframe, count = S.decode_pose_header(payload)
    return step, keyframe, np.frombuffer(payload, S.POSE_RECORD, count, S.POSE_HEADER.size)


# -- the command line, as a user runs it ----------------------------------------------------------

FAULTS = Path(__file__).parent / "faults"     # small programs that attack or break a recording


def fault_programs(folder: Path, *names: str) -> list[str]:
    """Copy tests/faults/NAME.py into `folder`; their file names, for the command line."""
    for name in names:
        (folder / f"{name}.py").write_text((FAULTS / f"{name}.py").read_text())
    return [f"{name}.py" for name in names]


def recording_processes(cli_pid: int, timeout: float = 60) -> dict:
    """The processes of the recording a `robocon` command at `cli_pid` runs, once all are up:
    {"recorder": pid, "simulation": pid} (robocon.supervisor's three processes, less itself)."""
    import time

    import psutil

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            kids = [p for p in psutil.Process(cli_pid).children()
                    if "resource_tracker" not in " ".join(p.cmdline())]
            grandkids = [p for k in kids for p in k.children()]
        except psutil.Error:
            kids = grandkids = []
        if len(kids) == 1 and len(grandkids) == 1:
            return {"recorder": kids[0].pid, "simulation": grandkids[0].pid}
        time.sleep(0.05)
    raise AssertionError(f"no recording processes under {cli_pid}")


def wait_for_seconds(folder: Path, name: str, seconds: float, timeout: float = 120) -> None:
    """Wait until the recording into folder/NAME has flushed `seconds` simulated seconds to
    NAME.partial (a recording meant to be interrupted must not end before: tests/faults/slow.py
    or a long --duration)."""
    import time

    partial = folder / f"{name}.partial"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if partial.exists():
            try:
                if read_match(partial).recorded_until >= seconds:
                    return
            except Exception:    # noqa: BLE001 - a file being written may be caught mid-chunk
                pass
        time.sleep(0.1)
    raise AssertionError(f"{partial} never reached {seconds} s")
