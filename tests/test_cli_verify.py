"""`robocon verify` as a user types it: exit 0 identical, 1 different, 2 bad file."""

import subprocess
import sys

import pytest

from robocon.formats import schema as S
from robocon.formats.reader import _scan
from robocon.formats.writer import MatchWriter
from robocon.formats.reader import read_match


def robocon(args, cwd):
    return subprocess.run([sys.executable, "-m", "robocon", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)


def test_verify_exit_statuses(tmp_path):
    (tmp_path / "bot.py").write_text("import time\nimport robot\nR = robot.Robot()\nfor i in range(3):\n"
                                     "    print('step', i)\n    time.sleep(1)\n")
    assert robocon(["record", "bot.py", "--duration", "4", "-q"], tmp_path).returncode == 0
    done = robocon(["verify", "match.mcap"], tmp_path)
    assert done.returncode == 0 and "identical" in done.stdout

    # A copy whose second print says something else: different, named at second 2.
    data = (tmp_path / "match.mcap").read_bytes()
    log = read_match(tmp_path / "match.mcap")
    messages, *_ = _scan(data, "match.mcap")
    writer = MatchWriter(tmp_path / "forged.mcap")
    for topic, _, t_ns, payload in messages:
        if topic == S.SCENE:
            writer.scene(log.scene)
        elif topic == S.FOX_SCENE:
            continue
        else:
            if topic == S.FOX_LOG and b"step 1" in payload:
                payload = payload.replace(b"step 1", b"step 9")
            writer.raw(topic, t_ns, payload)
    writer.finish()
    done = robocon(["verify", "forged.mcap", "--yes"], tmp_path)  # not recorded here: --yes to run it
    assert done.returncode == 1, done.stdout
    assert "second 2" in done.stdout and "step 9" in done.stdout

    (tmp_path / "junk.mcap").write_bytes(b"not a match")
    done = robocon(["verify", "junk.mcap"], tmp_path)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1


# -- the re-simulation runs in the supervised simulation process, never in the command line ---------

PATCHER = """\
import sys
import robot
R = robot.Robot()
# Try to make the comparison say "identical": it is not in this process.
for name, module in list(sys.modules.items()):
    if name.startswith("robocon.formats.diff") or name == "robocon.verify":
        module.compare = lambda *args, **kwargs: []
print("comparison here:", "robocon.verify" in sys.modules)
"""

ONLY_UNDER_VERIFY = """\
import itertools
import os
import time
import robot
R = robot.Robot()
time.sleep(1.5)
if os.path.exists({flag!r}):
    {fault}
print("done")
"""


def _forged(tmp_path, name, text, replacement):
    """A copy of match file `name` whose printed `text` says `replacement` instead."""
    data = (tmp_path / name).read_bytes()
    log = read_match(tmp_path / name)
    messages, *_ = _scan(data, name)
    writer = MatchWriter(tmp_path / "forged.mcap")
    for topic, _, t_ns, payload in messages:
        if topic == S.SCENE:
            writer.scene(log.scene)
        elif topic != S.FOX_SCENE:
            writer.raw(topic, t_ns, payload.replace(text, replacement) if topic == S.FOX_LOG else payload)
    writer.finish()
    return tmp_path / "forged.mcap"


def test_a_program_cannot_reach_the_comparison(tmp_path):
    (tmp_path / "patcher.py").write_text(PATCHER)
    assert robocon(["record", "patcher.py", "--duration", "2", "-q"], tmp_path).returncode == 0
    assert read_match(tmp_path / "match.mcap").logs[0].text == "comparison here: False"
    done = robocon(["verify", "match.mcap"], tmp_path)
    assert done.returncode == 0 and "identical" in done.stdout, done.stdout + done.stderr
    forged = _forged(tmp_path, "match.mcap", b"here: False", b"here: Nope!")
    done = robocon(["verify", str(forged), "--yes"], tmp_path)
    assert done.returncode == 1 and "DIFFERENT" in done.stdout and "Nope!" in done.stdout, done.stdout


@pytest.mark.parametrize("fault, says", [
    ("sum(itertools.count())", "robot 0's turn ran over 1 s of CPU time at stuck.py:8"),
    ("import ctypes; ctypes.string_at(0)", "robot 0 crashed the simulation process (Segmentation fault) at stuck.py:8"),
])
def test_a_fault_only_under_verify_is_contained_and_reported(tmp_path, fault, says):
    # A program that misbehaves only when re-simulated: the backstop (with verify's own
    # --wall-limit) or the crash handling of `record` ends the re-simulation; verify says so.
    flag = tmp_path / "now-verifying"
    (tmp_path / "stuck.py").write_text(ONLY_UNDER_VERIFY.format(flag=str(flag), fault=fault))
    assert robocon(["record", "stuck.py", "--duration", "3", "-q"], tmp_path).returncode == 0
    flag.write_text("")
    done = robocon(["verify", "match.mcap", "--wall-limit", "1"], tmp_path)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "DIFFERENT" in done.stdout and f"the re-simulation was aborted: {says}" in done.stdout, done.stdout
    assert "Traceback" not in done.stdout + done.stderr


def test_memory_only_under_verify_is_capped(tmp_path):
    # verify's --memory-limit caps the re-simulation as record's caps a recording: the program
    # that asks for 4 GB only when re-simulated gets a MemoryError at its own line.
    flag = tmp_path / "now-verifying"
    (tmp_path / "stuck.py").write_text(ONLY_UNDER_VERIFY.format(flag=str(flag), fault="hoard = bytearray(4 << 30)"))
    assert robocon(["record", "stuck.py", "--duration", "3", "-q"], tmp_path).returncode == 0
    flag.write_text("")
    done = robocon(["verify", "match.mcap", "--memory-limit", "256"], tmp_path)
    assert done.returncode == 1, done.stdout + done.stderr
    first = done.stdout.splitlines()[0]
    assert first.startswith("match.mcap: DIFFERENT: the re-simulation first diverges in second 2 (1-2 s): "
                            "robot 0's output differs at line 1"), done.stdout
    assert "MemoryError" in done.stdout and "stuck.py:8" in done.stdout, done.stdout
    assert "Traceback" not in done.stderr
