"""MatchWriter: records one match into an MCAP file, crash-safe (NAME.partial, renamed when whole).

All times are simulated time in integer nanoseconds (log_time = publish_time); nothing here reads the
wall clock, so identical calls give identical bytes.

The file is a conforming MCAP file (SPEC 7): every chunk has its message indexes (the TypeScript
reader @mcap/core refuses chunks without them), and messages are in log-time order in the file.
Robots run one after another within a physics step, each on its own clock, so their records arrive
slightly out of order; the writer holds each second's messages and writes them sorted by time
(stably: records of one time keep the order they were written in) when the second is flushed. The
engine never writes a record earlier than a second already flushed (every robot's clock has
reached it); the writer refuses one. Program sources and config files are also MCAP attachments.
"""

from __future__ import annotations

import hashlib
import json
import os
from operator import itemgetter
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from . import foxglove
from . import schema as S
from .partial import create_partial, mcap_writer, partial_path, publish
from .records import DataFile, Event, LogLine, Result, Scene, ScoreChange, ScoreSample, SeeRecord, StateHash

# Media types of the attachments: program sources and TOML config files.
PYTHON_MEDIA_TYPE = "text/x-python"
TOML_MEDIA_TYPE = "application/toml"
_ATTACHED_TOPICS = frozenset({S.INPUTS, S.SOURCE})
_by_time = itemgetter(0)


class MatchWriter:
    """Writes one match into NAME.partial beside NAME; finish() renames it to NAME.

    Given `mcap` (an object with mcap.writer.Writer's methods, such as formats.stream's
    StreamWriter), it writes through that instead and touches no file: whoever replays those
    calls owns the file (the recording process, robocon.recorder)."""

    def __init__(self, path: str | Path, *, mcap=None):
        self.path = Path(path)
        self.partial_path = partial_path(self.path)
        if mcap is None:
            self._file = create_partial(self.partial_path)
            self._writer = mcap_writer(self._file)
        else:
            self._file = None
            self._writer = mcap
        self._writer.start(profile=S.PROFILE, library=S.LIBRARY)
        self._channels: dict[str, int] = {}
        for spec in S.CHANNELS:
            sid = self._writer.register_schema(spec.schema_name, spec.schema_encoding, spec.schema_data)
            self._channels[spec.topic] = self._writer.register_channel(spec.topic, spec.message_encoding, sid)
        # (log_time, channel, payload) of the second being recorded, written sorted at flush().
        self._pending: list[tuple[int, int, bytes]] = []
        self._add = self._pending.append
        self._written_until = 0  # log time of the latest message written to the file
        self._attached: set[tuple[str, str]] = set()
        self._poses_id = self._channels[S.POSES]
        self._tf_id = self._channels[S.FOX_TF]
        self._n = -1  # bodies, known once scene() is written
        self._closed = False

    # -- generic -----------------------------------------------------------------------------

    def write_json(self, topic: str, t_ns: int, obj: Any) -> None:
        """Write obj as canonical JSON on one of schema.CHANNELS' JSON topics."""
        self._message(topic, t_ns, S.dumps(obj))
        if topic in _ATTACHED_TOPICS:
            self._attach_inputs(topic, t_ns, obj)

    def raw(self, topic: str, t_ns: int, payload: bytes) -> None:
        """Write an already-encoded message on `topic` (copying records between files); the
        sources and config files in it are attached as write_json would."""
        self._message(topic, t_ns, payload)
        if topic in _ATTACHED_TOPICS:
            try:
                obj = json.loads(payload)
            except (ValueError, RecursionError):  # not a record of its kind: nothing to attach
                return
            self._attach_inputs(topic, t_ns, obj)

    def _message(self, topic: str, t_ns: int, payload: bytes) -> None:
        self._check_open()
        t_ns = int(t_ns)
        if t_ns < self._written_until:
            raise ValueError(f"a {topic} record at {t_ns} ns comes after the file was flushed up to "
                             f"{self._written_until} ns: records must not go back in time")
        self._add((t_ns, self._channels[topic], payload))

    def _attach_inputs(self, topic: str, t_ns: int, obj: Any) -> None:
        """Attach the config files of an inputs record, or the text of a source record."""
        if not isinstance(obj, dict):
            return
        if topic == S.INPUTS and isinstance(obj.get("files"), dict):
            for name, text in obj["files"].items():
                if isinstance(text, str):
                    self._attach(t_ns, name, TOML_MEDIA_TYPE, text)
        elif topic == S.SOURCE and isinstance(obj.get("path"), str) and isinstance(obj.get("text"), str):
            self._attach(t_ns, obj["path"], PYTHON_MEDIA_TYPE, obj["text"])

    def _attach(self, t_ns: int, name: str, media_type: str, text: str) -> None:
        """An MCAP attachment, once per name and content (four robots load the same helper)."""
        data = text.encode("utf-8", "surrogatepass")  # a lone surrogate (JSON "\ud800") cannot fail it
        key = (name, hashlib.sha256(data).hexdigest())
        if key in self._attached:
            return
        self._attached.add(key)
        # create_time 0: "not available" in MCAP terms; the file's own time would be the wall clock.
        self._writer.add_attachment(create_time=0, log_time=int(t_ns), name=name, media_type=media_type,
                                    data=data)

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"{self.partial_path.name}: writer already closed")

    def _write_pending(self) -> None:
        """Hand the held messages to the MCAP writer in log-time order."""
        if self._n >= 0:
            self._encode_poses()
        pending, self._pending = self._pending, []
        self._add = self._pending.append
        if not pending:
            return
        pending.sort(key=_by_time)
        add = self._writer.add_message
        for t_ns, channel, payload in pending:
            add(channel, t_ns, payload, t_ns)
        self._written_until = pending[-1][0]

    # -- records -----------------------------------------------------------------------------

    def inputs(self, data: dict) -> None:
        """The match inputs (version, seed, resolved config, config files), at t=0; each config
        file is also attached."""
        self.write_json(S.INPUTS, 0, data)

    def source(self, t_ns: int, zone: int, path: str, text: str, python: int | None = None) -> None:
        """A program or helper module's source, written (and attached) as soon as it is loaded;
        python=2 notes that it was read as Python 2 (and translated)."""
        record = {"zone": zone, "path": path, "text": text}
        if python is not None:
            record["python"] = int(python)
        self.write_json(S.SOURCE, t_ns, record)

    def file(self, t_ns: int, zone: int, path: str, value: bytes | list[str]) -> None:
        """A data file (bytes) or a folder (a list of names) a program first read from its folder."""
        self.write_json(S.FILE, t_ns, DataFile(zone, path, value).to_json())

    def scene(self, scene: Scene) -> None:
        """The static scene (t=0), plus its foxglove.SceneUpdate on /scene; fixes the body list."""
        if self._n >= 0:
            raise ValueError("scene() may be written only once")
        bodies = scene.bodies
        self.write_json(S.SCENE, 0, scene.to_json())
        self.write_json(S.FOX_SCENE, 0, foxglove.scene_update(scene))
        n = self._n = len(bodies)
        # Poses are encoded a second at a time, when the held messages are written: each step
        # only copies its poses (as float32, what the file stores) into the next row of a block
        # and holds a place for its messages; _encode_poses then finds every step's changed
        # bodies in one vectorised comparison and slices one array of records into messages.
        self._block = np.empty((S.KEYFRAME_STEPS, n, 3), np.float32)
        self._rows: list[tuple[int, int, int, int]] = []  # (t_ns, step, pose slot, /tf slot or -1)
        self._last = np.zeros((n, 3), np.float32)     # the latest pose written before the block
        self._tf_last = np.zeros((n, 3), np.float32)  # the latest /tf pose before the block
        self._body_index = np.arange(n, dtype=np.uint16)
        self._started = False
        self._tf_started = False
        self._tf = foxglove.FrameTransforms(bodies)

    def poses(self, t_ns: int, step: int, poses: np.ndarray) -> None:
        """Pose (x, y, theta) of every body at one physics step; writes a keyframe or the changed
        bodies, and /tf every TF_STEPS steps."""
        if self._n < 0 or self._closed:
            self._check_open()
            raise ValueError("scene() must be written before poses()")
        if t_ns < self._written_until:
            raise ValueError(f"poses at {t_ns} ns come after the file was flushed up to {self._written_until} ns")
        if poses.shape != (self._n, 3):
            raise ValueError(f"poses has shape {poses.shape}, expected {(self._n, 3)}")
        rows = self._rows
        if len(rows) == len(self._block):
            self._block = np.concatenate([self._block, np.empty_like(self._block)])
        np.copyto(self._block[len(rows)], poses, casting="same_kind")
        # Places held in the time-ordered messages, filled in by _encode_poses.
        pending = self._pending
        slot = len(pending)
        pending.append((t_ns, self._poses_id, b""))
        tf_slot = -1
        if step % S.TF_STEPS == 0:
            tf_slot = slot + 1
            pending.append((t_ns, self._tf_id, b""))
        rows.append((t_ns, step, slot, tf_slot))

    def _encode_poses(self) -> None:
        """Encode the held steps' pose and /tf messages into their places among the held messages.

        A pose message holds the bodies whose pose differs from the step before (all of them in a
        keyframe); a /tf message the bodies whose pose differs from the /tf step before (all of
        them every TF_FULL_STEPS steps), and none is written if no body moved."""
        rows, self._rows = self._rows, []
        if not rows:
            return
        pending, n, m = self._pending, self._n, len(rows)
        block = self._block[:m]
        before = np.concatenate([self._last[None], block[:-1]])
        changed = (block != before).any(axis=2)           # (steps, bodies)
        keyframe = [step % S.KEYFRAME_STEPS == 0 for _, step, _, _ in rows]
        if not self._started:
            self._started = True
            keyframe[0] = True
        changed[keyframe] = True
        records = np.empty((m, n), S.POSE_RECORD)
        records["i"] = self._body_index
        records["p"] = block
        data = records[changed].tobytes()
        size, header, at = S.POSE_RECORD.itemsize, S.POSE_HEADER.pack, 0
        for (t_ns, step, slot, _), count, key in zip(rows, changed.sum(axis=1).tolist(), keyframe):
            end = at + count * size
            pending[slot] = (t_ns, self._poses_id, header(step, S.FLAG_KEYFRAME if key else 0, count) + data[at:end])
            at = end
        self._last = block[-1].copy()
        tf_rows = [k for k, row in enumerate(rows) if row[3] >= 0]
        if tf_rows:
            self._encode_tf([rows[k] for k in tf_rows], block[tf_rows])

    def _encode_tf(self, rows, block: np.ndarray) -> None:
        pending = self._pending
        moved = (block != np.concatenate([self._tf_last[None], block[:-1]])).any(axis=2)
        values = block.tolist()
        dropped = False
        for k, (t_ns, step, _, slot) in enumerate(rows):
            if step % S.TF_FULL_STEPS == 0 or not self._tf_started:
                self._tf_started = True
                idx = range(self._n)
                poses = values[k]
            else:
                idx = moved[k].nonzero()[0].tolist()
                if not idx:
                    pending[slot] = None
                    dropped = True
                    continue
                poses = [values[k][i] for i in idx]
            pending[slot] = (t_ns, self._tf_id, self._tf.encode(t_ns, idx, poses))
        self._tf_last = block[-1].copy()
        if dropped:
            pending[:] = [p for p in pending if p is not None]

    def log(self, t_ns: int, zone: int, stream: str, text: str, file: str | None, line: int | None) -> None:
        """One printed line as foxglove.Log; stream is a records.Stream."""
        self.write_json(S.FOX_LOG, t_ns, LogLine(t_ns, zone, stream, text, file, line).to_json())

    def event(self, t_ns: int, zone: int | None, kind: str, **fields) -> None:
        """A robot event of a records.EventKind, with the fields of its kind."""
        self.write_json(S.EVENTS, t_ns, Event(t_ns, zone, kind, fields).to_json())

    def score(self, t_ns: int, scores: Mapping[int, int]) -> None:
        """A live score sample: team -> points."""
        self.write_json(S.SCORE, t_ns, ScoreSample(t_ns, scores).to_json())

    def score_change(self, change: ScoreChange) -> None:
        """Why the score changed at the sample of change.t_ns (written after that sample)."""
        self.write_json(S.SCORE_CHANGE, change.t_ns, change.to_json())

    def state_hash(self, t_ns: int, second: int, digest: str) -> None:
        """The state hash of one simulated second."""
        self.write_json(S.HASH, t_ns, StateHash(t_ns, second, digest).to_json())

    def see(self, t_ns: int, record: SeeRecord) -> None:
        """One R.see(): camera, markers returned and markers rejected with their reasons."""
        self.write_json(S.SEE, t_ns, record.to_json())

    def result(self, t_ns: int, result: Result) -> None:
        """The final result, once, at the end."""
        self.write_json(S.RESULT, t_ns, result.to_json())

    # -- file life cycle ---------------------------------------------------------------------

    def flush(self) -> None:
        """End the current chunk and hand everything to the OS (the file then opens up to here)."""
        self._check_open()
        self._write_pending()
        self._writer.flush()
        if self._file is not None:
            self._file.flush()

    def finish(self) -> Path:
        """Write the summary and footer, fsync, and rename NAME.partial to NAME."""
        self._check_open()
        self._write_pending()
        self._writer.finish()
        self._closed = True
        if self._file is not None:
            publish(self._file, self.partial_path, self.path)
        return self.path

    def close_partial(self) -> None:
        """Flush and close without footer or rename (crash path); NAME.partial stays readable."""
        if self._closed:
            return
        try:
            self._write_pending()
            self._writer.flush()
        finally:
            self._close_file()

    def _close_file(self) -> None:
        self._closed = True
        if self._file is None:
            return
        try:
            self._file.flush()
            os.fsync(self._file.fileno())
        finally:
            self._file.close()
