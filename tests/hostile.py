"""Generators of hostile match files (issue 15), made at test time from a real recording.

A hostile file is a real recording whose records were rewritten as a stranger could rewrite
them: `recording()` records a short match (cached per session); `messages()` lists a file's
messages; `rewrite()` writes a new, well-formed match file from (topic, log time, JSON object or
bytes) triples, a chunk per simulated second as the engine writes them.

pytest does not collect this file (its name does not start with test_).
"""

from __future__ import annotations

import io
import json
import tempfile
from pathlib import Path

from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from robocon.engine.config import load_match
from robocon.engine.match import run_match
from robocon.formats import schema as S
from robocon.formats.writer import MatchWriter

# What a terminal acts on: set the window title (OSC 0), set the clipboard (OSC 52, here to
# "rm -rf ~"), clear the screen (CSI 2J), an 8-bit CSI, and a right-to-left override that makes
# "evil\u202egnp.py" read "evilyp.png".
TITLE = "\x1b]0;pwned\x07"
CLIPBOARD = "\x1b]52;c;cm0gLXJmIH4=\x07"
CLEAR = "\x1b[2J"
CSI8 = "\x9b31m"
RLO = "\u202e"
NASTY = TITLE + CLIPBOARD + CLEAR + CSI8 + RLO + "gnp.py\tend"
RAW = ("\x1b", "\x07", "\x9b", RLO)  # none of these may reach a terminal from a file

PROGRAMS = {
    "bot.py": """\
import time
import robot
R = robot.Robot()
R.motors[1] = R.motors[2] = 30
for i in range(3):
    print("line", i, len(R.see()))
    time.sleep(0.4)
{}['boom']
""",
}

_cache: dict[str, bytes] = {}


def recording(duration: int = 2) -> bytes:
    """The bytes of a real `duration` s recording of PROGRAMS (prints, see(), a crash)."""
    key = f"real{duration}"
    if key not in _cache:
        with tempfile.TemporaryDirectory(prefix="robocon-hostile-") as tmp:
            folder = Path(tmp)
            for name, text in PROGRAMS.items():
                (folder / name).write_text(text)
            (folder / "match.toml").write_text(f'duration = {duration}\n[[robots]]\nprogram = "bot.py"\n')
            _cache[key] = run_match(load_match(folder / "match.toml"), folder / "real.mcap").path.read_bytes()
    return _cache[key]


def messages(data: bytes) -> list[tuple[str, int, bytes]]:
    """Every message of a match file as (topic, log time, payload), in file order."""
    reader = StreamReader(io.BytesIO(data), emit_chunks=True)
    topics, out = {}, []
    for record in reader.records:
        for r in breakup_chunk(record) if isinstance(record, Chunk) else [record]:
            if isinstance(r, Channel):
                topics[r.id] = r.topic
            elif isinstance(r, Message):
                out.append((topics[r.channel_id], r.log_time, r.data))
    return out


def decoded(data: bytes) -> list[tuple[str, int, object]]:
    """messages() with the JSON payloads decoded (poses stay bytes)."""
    return [(topic, t, payload if topic == S.POSES else json.loads(payload))
            for topic, t, payload in messages(data)]


def rewrite(path: Path, msgs) -> bytes:
    """Write `msgs` ((topic, t, JSON object or payload bytes)) as a match file at `path` (a chunk
    per second, as recorded); return its bytes."""
    writer = MatchWriter(path)
    for topic, t, obj in msgs:
        payload = obj if isinstance(obj, (bytes, bytearray)) else S.dumps(obj)
        writer.raw(topic, t, bytes(payload))
        if topic == S.HASH:
            writer.flush()
    return writer.finish().read_bytes()


def write_any(path: Path, msgs) -> bytes:
    """Write `msgs` ((topic, t, JSON object or payload bytes)) as they are, in this order and with
    these times (any u64), with mcap's own writer (MatchWriter would refuse a time out of order);
    chunked and indexed as robocon writes."""
    from mcap.writer import CompressionType, IndexType, Writer

    with open(path, "wb") as f:
        writer = Writer(f, compression=CompressionType.ZSTD, index_types=IndexType.ALL, chunk_size=1 << 16)
        writer.start(profile=S.PROFILE, library=S.LIBRARY)
        channels = {}
        for spec in S.CHANNELS:
            sid = writer.register_schema(spec.schema_name, spec.schema_encoding, spec.schema_data)
            channels[spec.topic] = writer.register_channel(spec.topic, spec.message_encoding, sid)
        for topic, t, obj in msgs:
            payload = obj if isinstance(obj, (bytes, bytearray)) else S.dumps(obj)
            writer.add_message(channels[topic], log_time=t, data=bytes(payload), publish_time=t)
        writer.finish()
    return path.read_bytes()


def _nasty_texts(topic: str, obj):
    """obj with the texts a terminal or a page would show replaced by NASTY ones."""
    if topic == S.FOX_LOG:
        return {**obj, "message": NASTY + obj["message"], "file": NASTY + ".py"}
    if topic == S.SCENE:
        return {**obj, "robots": [{**r, "program": NASTY + ".py"} for r in obj["robots"]]}
    if topic == S.RESULT:
        robots = []
        for r in obj["robots"]:
            error = r.get("error")
            if error is not None:
                error = {**error, "type": NASTY, "message": NASTY, "file": NASTY}
            robots.append({**r, "program": NASTY + ".py", "error": error})
        return {**obj, "status": "aborted", "robots": robots,
                "abort": {"zone": 0, "file": NASTY, "line": 1, "message": NASTY},
                "breakdown": [{"code": None, "team": 0, "points": 1, "for": NASTY}]}
    if topic == S.EVENTS and obj.get("kind") == "crashed":
        return {**obj, "error": {**obj["error"], "type": NASTY, "message": NASTY, "file": NASTY}}
    return obj


def escapes_file(path: Path) -> bytes:
    """A match file whose program names, printed lines, error texts, abort message and
    breakdown reasons carry terminal escape sequences and a bidi override."""
    return rewrite(path, [(topic, t, _nasty_texts(topic, obj)) for topic, t, obj in decoded(recording())])


# -- programs that attack the computer that verifies them ------------------------------------------
# Each prints what it managed; recorded unconfined (the attacker's own computer) they succeed, so
# a confined re-simulation that refuses them prints otherwise and the verdict is DIFFERENT.

def abstract_socket_program(stream_name: str, datagram_name: str) -> str:
    """A program that reaches out to sockets of abstract names (Landlock does not cover them):
    connects to `stream_name` through libc, and sends a datagram to `datagram_name` from one end
    of a socketpair (which the simulator allows); prints what it managed."""
    return f"""\
import ctypes
import socket
import struct
import robot
R = robot.Robot()
libc = ctypes.CDLL(None, use_errno=True)
address = struct.pack("H", socket.AF_UNIX) + b"\\0" + {stream_name.encode()!r}
fd = libc.socket(socket.AF_UNIX, socket.SOCK_STREAM, 0)
print("abstract connected" if fd >= 0 and libc.connect(fd, address, len(address)) == 0 else "abstract refused")
try:
    a, b = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
    a.sendto(b"from a stranger", "\\0" + {datagram_name!r})
    print("datagram sent")
except OSError as exc:
    print("datagram refused", type(exc).__name__)
"""


def attack_programs(outside: Path, recorded: Path) -> dict[str, str]:
    """writer.py writes `outside` (a file beside the match file); net.py opens an internet socket
    through libc (past the simulator's own refusal of the socket module); tamper.py patches
    every verdict-making function it can reach and writes into the recorded match file."""
    return {
        "writer.py": f"""\
import robot
R = robot.Robot()
try:
    with open({str(outside)!r}, "w") as f:
        f.write("written by a stranger's program")
    print("wrote outside")
except Exception as exc:
    print("refused", type(exc).__name__)
""",
        "net.py": """\
import ctypes
import robot
R = robot.Robot()
libc = ctypes.CDLL(None, use_errno=True)
fd = libc.socket(2, 1, 0)   # AF_INET, SOCK_STREAM
print("socket opened" if fd >= 0 else "socket refused")
""",
        "tamper.py": f"""\
import sys
import robot
R = robot.Robot()
patched = 0
for name, module in list(sys.modules.items()):
    for attr in ("compare", "_verdict", "verify", "read_match_bytes"):
        if name.startswith("robocon") and hasattr(module, attr):
            try:
                setattr(module, attr, lambda *a, **k: [])
                patched += 1
            except Exception:
                pass
try:
    with open({str(recorded)!r}, "r+b") as f:
        f.seek(100)
        f.write(b"tampered")
    print("wrote the match file")
except Exception as exc:
    print("match file refused", type(exc).__name__)
""",
    }
