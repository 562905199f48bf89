"""Match files are conforming MCAP files that the official readers read whole (SPEC 7).

Three files as users make them: the demo recorded by `robocon record`, a recording interrupted
with Ctrl-C (finished, marked interrupted), and a recording killed outright (`kill -9` of every
process: a `.partial` is left) and then finished by formats.repair, as `robocon` does. Each is
read by the official readers: Foxglove's TypeScript reader `@mcap/core` under Node (the one
Foxglove Studio and Lichtblick use; tests/node, installed by `.ci/run` with `npm ci`) and the
Python `mcap` reader, and checked against the rules of `mcap doctor --strict-message-order`
(tests/mcap_doctor.py).

The Node tests are skipped when Node or tests/node/node_modules is missing, except under
ROBOCON_CI=1 (set by .ci/run), where that is a failure.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import signal
import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Message
from mcap.stream_reader import StreamReader
from mcap.writer import IndexType, Writer

import mcap_doctor
from conftest import wait_for_seconds
from robocon.formats import schema as S
from robocon.formats.reader import read_match
from robocon.formats.repair import finish_partial
from robocon.formats.writer import MatchWriter

NODE_DIR = Path(__file__).parent / "node"
FOXGLOVE_SCHEMAS = Path(resources.files("robocon.formats").joinpath("foxglove_schemas"))
OLD_FILE = Path(__file__).parent / "data" / "unindexed-demo-2s.mcap"


def _node_ready() -> str | None:
    """Why the Node reader cannot run here, or None."""
    if shutil.which("node") is None:
        return "node is not installed"
    if not (NODE_DIR / "node_modules" / "@mcap" / "core").is_dir():
        return f"the npm packages are not installed: run `npm ci --prefix {NODE_DIR}`"
    return None


def need_node():
    why = _node_ready()
    if why is None:
        return
    if os.environ.get("ROBOCON_CI") == "1":
        pytest.fail(f"@mcap/core is required under ROBOCON_CI=1: {why}")
    pytest.skip(why)


def read_with_mcap_core(path: Path) -> dict:
    done = subprocess.run(["node", str(NODE_DIR / "read_mcap.mjs"), str(path)], capture_output=True, text=True,
                          timeout=120)
    assert done.stdout, done.stderr
    return json.loads(done.stdout)


def file_order(data: bytes):
    """(topic, log_time, payload) of every message and (name, media_type, data) of every
    attachment, in file order, as the Python mcap stream reader gives them."""
    channels, messages, attachments = {}, [], []
    for record in StreamReader(io.BytesIO(data), validate_crcs=True).records:
        if isinstance(record, Channel):
            channels[record.id] = record.topic
        elif isinstance(record, Message):
            messages.append((channels[record.channel_id], record.log_time, record.data))
        elif isinstance(record, Attachment):
            attachments.append((record.name, record.media_type, record.data))
    return messages, attachments


def digest(messages) -> str:
    """The digest read_mcap.mjs computes: (topic, log time, payload) in the order read."""
    h = hashlib.sha256()
    for topic, t, payload in messages:
        h.update(f"{topic}\n{t}\n{len(payload)}\n".encode())
        h.update(payload)
    return h.hexdigest()


def partial_messages(data: bytes):
    """The messages of a .partial's whole chunks (its last records may be cut off)."""
    channels, messages = {}, []
    try:
        for record in StreamReader(io.BytesIO(data)).records:
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Message):
                messages.append((channels[record.channel_id], record.log_time, record.data))
    except Exception:  # the cut: everything before it has been collected
        pass
    return messages


def _robocon(*args, cwd, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "robocon", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """{"demo": path, "interrupted": path, "partial": path, "repaired": path}."""
    tmp = tmp_path_factory.mktemp("conformance")
    out = {}
    # the demo, as `robocon record` writes it
    demo = _robocon("record", "-q", "-o", "demo.mcap", cwd=tmp)
    assert demo.wait(timeout=300) == 0, demo.stderr.read()
    out["demo"] = tmp / "demo.mcap"
    # Ctrl-C a long demo recording once it has a few seconds
    proc = _robocon("record", "-q", "--duration", "3600", "-o", "interrupted.mcap", cwd=tmp)
    wait_for_seconds(tmp, "interrupted.mcap", 3)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    out["interrupted"] = tmp / "interrupted.mcap"
    # kill -9 every process of a recording: only the .partial is left; then finish it
    proc = _robocon("record", "-q", "--duration", "3600", "-o", "killed.mcap", cwd=tmp, start_new_session=True)
    wait_for_seconds(tmp, "killed.mcap", 3)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert not (tmp / "killed.mcap").exists()
    out["partial"] = tmp / "partial-copy.mcap.partial"
    shutil.copy(tmp / "killed.mcap.partial", out["partial"])
    out["repaired"] = finish_partial(tmp / "killed.mcap.partial", tmp / "killed.mcap", "aborted").path
    return out


WHOLE = ["demo", "interrupted", "repaired"]


@pytest.mark.parametrize("kind", WHOLE)
def test_mcap_core_reads_every_message(files, kind):
    need_node()
    path = files[kind]
    messages, attachments = file_order(path.read_bytes())
    got = read_with_mcap_core(path)
    assert got["error"] is None
    for how in ("stream", "indexed"):
        read = got[how]
        assert read["messages"] == len(messages) > 250   # 85 a second
        assert read["log_time_order"], how
        assert read["digest"] == digest(messages), how  # the same bytes, in the file's order
        assert [a["name"] for a in read["attachments"]] == [a[0] for a in attachments]
    assert got["indexed"]["chunks_without_message_indexes"] == 0
    assert got["indexed"]["statistics_messages"] == len(messages)
    assert got["stream"]["footer"] and got["stream"]["complete"]
    log = read_match(path)
    assert log.complete == (kind == "demo") and log.recorded_until >= 3
    assert log.result.status == {"demo": "complete", "interrupted": "interrupted", "repaired": "aborted"}[kind]


def test_mcap_core_reads_a_partial_up_to_its_cut(files):
    need_node()
    data = files["partial"].read_bytes()
    got = read_with_mcap_core(files["partial"])
    assert got["error"] is None and got["indexed"] is None  # no footer: nothing to index from
    messages = partial_messages(data)
    assert got["stream"]["messages"] == len(messages) > 100
    assert got["stream"]["digest"] == digest(messages) and got["stream"]["log_time_order"]
    assert not got["stream"]["footer"]


@pytest.mark.parametrize("kind", WHOLE)
def test_doctor_strict_message_order_is_clean(files, kind):
    assert mcap_doctor.diagnose(files[kind].read_bytes()) == []


def test_doctor_partial_is_clean_up_to_its_cut(files):
    data = files["partial"].read_bytes()
    # Up to its last chunk whose message indexes are all there (a complete record follows them).
    frames = list(mcap_doctor.whole_records(data))
    cut = max(offset + len(raw) for (offset, opcode, raw), (_, after, _) in zip(frames, frames[1:])
              if opcode == mcap_doctor.MESSAGE_INDEX and after != mcap_doctor.MESSAGE_INDEX)
    assert cut > len(data) // 2
    assert mcap_doctor.diagnose(data[:cut], complete=False) == []


@pytest.mark.parametrize("kind", WHOLE)
def test_python_mcap_reader_reads_every_message_in_order(files, kind):
    messages, _ = file_order(files[kind].read_bytes())
    with open(files[kind], "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(messages)
        assert all(index.message_index_offsets for index in summary.chunk_indexes)
        by_time = [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(log_time_order=True)]
    assert by_time == messages  # the file is already in log-time order


@pytest.mark.parametrize("kind", WHOLE)
def test_every_message_is_valid_against_its_schema(files, kind):
    # Foxglove's channels against Foxglove's published schemas (the file carries them, as vendored
    # in formats/foxglove_schemas), robocon's own against theirs.
    from jsonschema import Draft202012Validator

    validators, counts = {}, {}
    with open(files[kind], "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding != "json":
                continue
            if channel.topic not in validators:
                validators[channel.topic] = Draft202012Validator(json.loads(schema.data))
            error = next(validators[channel.topic].iter_errors(json.loads(message.data)), None)
            assert error is None, f"{channel.topic} at {message.log_time}: {error.message} at {list(error.path)}"
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert counts[S.FOX_SCENE] == 1 and counts[S.FOX_TF] >= 4 and counts[S.SCORE] > 10  # 3 s at least
    if kind == "demo":
        assert counts[S.FOX_LOG] > 10 and counts[S.SEE] > 10 and counts[S.RESULT] == 1
    for name, topic in (("Log", S.FOX_LOG), ("FrameTransforms", S.FOX_TF), ("SceneUpdate", S.FOX_SCENE)):
        assert validators[topic].schema == json.loads((FOXGLOVE_SCHEMAS / f"{name}.json").read_text())


def test_the_official_log_schema_refuses_a_bad_line():
    from jsonschema import Draft202012Validator

    validator = Draft202012Validator(json.loads((FOXGLOVE_SCHEMAS / "Log.json").read_text()))
    line = {"timestamp": {"sec": 1, "nsec": 5}, "level": 2, "message": "hi", "name": "robot0", "file": "a.py",
            "line": 3}
    assert validator.is_valid(line)
    assert not validator.is_valid({**line, "level": 7})
    assert not validator.is_valid({**line, "timestamp": {"sec": 1, "nsec": 1_000_000_000}})


@pytest.mark.parametrize("kind", WHOLE)
def test_sources_and_configs_are_attachments(files, kind):
    log = read_match(files[kind])
    with open(files[kind], "rb") as f:
        attachments = {a.name: (a.media_type, a.data) for a in make_reader(f).iter_attachments()}
    expected = {path: ("text/x-python", text.encode()) for path, text in log.sources.items()}
    expected.update({path: ("application/toml", text.encode()) for path, text in log.inputs["files"].items()})
    assert attachments == expected
    assert set(attachments) == {"demo.toml", "prospector.py", "arena_map.py", "position.py", "motion.py"}


def test_attachments_of_a_partial_are_in_it(files):
    # written as soon as loaded, so a recording killed at any moment keeps them
    names = []
    try:
        for record in StreamReader(io.BytesIO(files["partial"].read_bytes())).records:
            if isinstance(record, Attachment):
                names.append(record.name)
    except Exception:  # the cut
        pass
    assert sorted(names) == ["arena_map.py", "demo.toml", "motion.py", "position.py", "prospector.py"]


def test_doctor_finds_what_it_checks(tmp_path):
    # out of log-time order, and a chunk without message indexes: the checks can fail
    def write(path, times, index_types=IndexType.ALL):
        with open(path, "wb") as f:
            w = Writer(f, index_types=index_types)
            w.start(library="test")
            sid = w.register_schema("s", "jsonschema", b"{}")
            cid = w.register_channel("/t", "json", sid)
            for t in times:
                w.add_message(cid, t, b"{}", t)
                w.flush()
            w.finish()
        return path.read_bytes()

    assert mcap_doctor.diagnose(write(tmp_path / "ok.mcap", [1, 2, 2, 3])) == []
    errors = mcap_doctor.diagnose(write(tmp_path / "order.mcap", [1, 3, 2]))
    assert errors == ["chunk at 305: Message.log_time 2 on '/t' is less than the latest log time 3"]
    assert mcap_doctor.diagnose((tmp_path / "order.mcap").read_bytes(), strict_message_order=False) == []
    errors = mcap_doctor.diagnose(write(tmp_path / "noindex.mcap", [1, 2], IndexType.CHUNK))
    assert any("no message index for channel 1" in e for e in errors)
    assert any("has no message index offsets" in e for e in errors)


def test_writer_orders_each_second_and_refuses_going_back(tmp_path):
    w = MatchWriter(tmp_path / "m.mcap")
    w.inputs({"version": "x", "seed": 0, "config": {}, "files": {}})
    w.event(30, 1, "motor", index=1, value=50)
    w.event(10, 2, "motor", index=1, value=20)   # another robot's turn, earlier on its own clock
    w.event(30, 3, "servo", index=1, value=5)
    w.flush()
    with pytest.raises(ValueError, match="records must not go back in time"):
        w.event(29, 1, "motor", index=2, value=1)
    w.event(30, 1, "motor", index=2, value=1)   # the same time as the flushed second is fine
    w.finish()
    events = [(m.log_time, json.loads(m.data)["zone"]) for _, _, m in
              make_reader(open(tmp_path / "m.mcap", "rb")).iter_messages(topics=[S.EVENTS], log_time_order=False)]
    assert events == [(10, 2), (30, 1), (30, 3), (30, 1)]   # sorted, stable among equal times


def test_reader_reads_files_without_message_indexes():
    # written before message indexes (robocon 0.1.0 as first released): still read whole
    data = OLD_FILE.read_bytes()
    assert any("no message index" in e for e in mcap_doctor.diagnose(data))
    log = read_match(OLD_FILE)
    assert log.complete and log.recorded_until == 2.0 and not log.notes
    assert set(log.sources) == {"prospector.py", "arena_map.py", "position.py", "motion.py"}
    assert len(log.pose_times) == 2 * 64 + 1 and len(log.hashes) == 2
