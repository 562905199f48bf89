"""Finishing a recording that its process could not finish (killed, hung, crashed).

The `.partial` file holds every whole simulated second; `finish_partial` copies those records
into a complete match file, adds a result record saying how and when the recording ended, and
renames it into place, so `info`, `replay` and `verify` see a finished, honestly marked file.
"""

from __future__ import annotations

import os
from pathlib import Path

from robocon.formats import schema as S
from robocon.formats.reader import MatchFileError, _scan, read_match_bytes
from robocon.formats.records import Abort, Recording, Result, Status
from robocon.formats.summary import final_robots, match_duration, match_seed
from robocon.formats.units import NS, TEAMS
from robocon.formats.writer import MatchWriter


def finish_partial(partial: str | Path, path: str | Path, status: Status, abort: Abort | None = None) -> Recording:
    """Turn `partial` into the complete match file `path`, ended with `status` (aborted or
    interrupted) at its last whole second. Raises MatchFileError if nothing usable is there."""
    partial, path = Path(partial), Path(path)
    try:
        data = partial.read_bytes()
    except OSError as exc:
        raise MatchFileError(str(partial), f"cannot read: {exc.strerror or exc}") from None
    log = read_match_bytes(data, str(partial))
    messages, _, _, _ = _scan(data, str(partial))
    end_ns = round(log.recorded_until * NS)
    keep = [m for m in messages if m[2] <= end_ns and m[0] != S.RESULT]
    last = log.scores[-1].scores if log.scores else {}
    result = Result(status=Status(status), recorded_until=log.recorded_until, duration=match_duration(log),
                    seed=match_seed(log), scores={team: int(last.get(team, 0)) for team in TEAMS},
                    robots=final_robots(log), abort=abort)

    staging = path.with_name(path.name + ".finishing")
    writer = MatchWriter(staging)
    try:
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
    except BaseException:
        writer.close_partial()
        raise
    os.replace(staging, path)
    try:
        os.unlink(partial)
    except OSError:
        pass
    return Recording(path, result)
