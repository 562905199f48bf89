"""Finishing a recording that its process could not finish (killed, hung, crashed, disk full).

The `.partial` file holds every whole simulated second; `finish_partial` copies those records
into a complete match file, adds a result record saying how and when the recording ended, and
renames it into place, so `info`, `replay` and `verify` see a finished, honestly marked file.
It leaves nothing behind when it fails: the copy is made in a fresh file beside the target and
removed again.
"""

from __future__ import annotations

import io
import os
import secrets
from pathlib import Path

from robocon.formats import schema as S
from robocon.formats.reader import MatchFileError, _scan, read_match_bytes
from robocon.formats.records import Abort, Recording, Result, Status
from robocon.formats.summary import final_robots, match_duration, match_seed
from robocon.formats.units import NS, TEAMS
from robocon.formats.partial import create_partial, mcap_writer, publish
from robocon.formats.writer import MatchWriter


def finish_partial(partial: str | Path, path: str | Path, status: Status, abort: Abort | None = None, *,
                   data: bytes | None = None) -> Recording:
    """Turn `partial` into the complete match file `path`, ended with `status` (aborted or
    interrupted) at its last whole second. Raises MatchFileError if nothing usable is there,
    OSError if the finished file cannot be written (`partial` is then left as it was).
    data: the bytes written into `partial`, as its writer kept them (robocon.recorder: what is
    on disk may have been changed by another program); read from `partial` if None."""
    partial, path = Path(partial), Path(path)
    if data is None:
        data = _read(partial)
    staging = path.with_name(f"{path.name}.{secrets.token_hex(4)}.finishing")
    file = create_partial(staging)
    try:
        with file:
            result = _finish(data, str(partial), status, abort, file)
            publish(file, staging, path)
    except BaseException:
        _unlink(staging)
        raise
    _unlink(partial)
    return Recording(path, result)


def finish_cut(partial: str | Path, path: str | Path, size: int, status: Status, abort: Abort | None = None, *,
               data: bytes | None = None) -> Recording:
    """Finish a recording whose disk filled up: cut `partial` back to `size` bytes (the end of
    its last whole second), then finish it as finish_partial does; if there is no room for a
    copy, finish it in place (it then needs room only for its result and index). Raises OSError
    if even that does not fit: `partial` is then left cut at its last whole second. data: as
    for finish_partial (its first `size` bytes are used)."""
    partial, path = Path(partial), Path(path)
    os.truncate(partial, size)
    if data is not None:
        data = data[:size]
    try:
        return finish_partial(partial, path, status, abort, data=data)
    except OSError:
        pass
    if data is None:
        data = _read(partial)
    finished = io.BytesIO()
    result = _finish(data, str(partial), status, abort, finished)
    fd = os.open(partial, os.O_WRONLY | getattr(os, "O_BINARY", 0))
    try:
        try:
            _write_all(fd, finished.getbuffer())
            os.ftruncate(fd, finished.tell())
            os.fsync(fd)
        except OSError:
            # Put the cut file back as it was: rewriting blocks it already had needs no room.
            os.lseek(fd, 0, os.SEEK_SET)
            _write_all(fd, data)
            os.ftruncate(fd, len(data))
            raise
    finally:
        os.close(fd)
    os.replace(partial, path)
    return Recording(path, result)


def _read(partial: Path) -> bytes:
    try:
        return partial.read_bytes()
    except OSError as exc:
        raise MatchFileError(str(partial), f"cannot read: {exc.strerror or exc}") from None


def _finish(data: bytes, name: str, status: Status, abort: Abort | None, stream) -> Result:
    """Write the finished match file of the partial file `data` onto `stream`; its result."""
    log = read_match_bytes(data, name)
    messages, _, _, _ = _scan(data, name)
    end_ns = round(log.recorded_until * NS)
    keep = [m for m in messages if m[2] <= end_ns and m[0] != S.RESULT]
    last = log.scores[-1].scores if log.scores else {}
    result = Result(status=Status(status), recorded_until=log.recorded_until, duration=match_duration(log),
                    seed=match_seed(log), scores={team: int(last.get(team, 0)) for team in TEAMS},
                    robots=final_robots(log), abort=abort)
    writer = MatchWriter(name, mcap=mcap_writer(stream))
    # MatchWriter registers its channels itself; scene() also sets up pose encoding.
    scene_written = False
    for topic, _encoding, t_ns, payload in keep:
        if topic == S.SCENE and not scene_written:
            writer.scene(log.scene)
            scene_written = True
        elif topic == S.FOX_SCENE:
            continue
        else:
            writer.raw(topic, t_ns, payload)
    writer.result(end_ns, result)
    writer.finish()
    return result


def _write_all(fd: int, data) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _unlink(path: Path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass
