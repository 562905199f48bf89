"""`robocon verify` as a user types it: exit 0 identical, 1 different, 2 bad file."""

import subprocess
import sys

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
    done = robocon(["verify", "forged.mcap"], tmp_path)
    assert done.returncode == 1, done.stdout
    assert "second 2" in done.stdout and "step 9" in done.stdout

    (tmp_path / "junk.mcap").write_bytes(b"not a match")
    done = robocon(["verify", "junk.mcap"], tmp_path)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
