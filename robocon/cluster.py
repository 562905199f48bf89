"""robocon batch on a Dask distributed cluster (`--scheduler tcp://HOST:PORT`, robocon[cluster]).

No shared file system is assumed: each task carries its match's inputs (the resolved config
and every file of its programs' folders, as they are here), the worker lays them out in a
temporary folder with the same names and records the match there with robocon.supervisor.record,
exactly as `robocon record` would (its own recording and simulation processes: the backstop,
the memory cap, a crash contained to that match), and the finished file's bytes come back to
be written into the output folder here. The workers need robocon (the same version) installed;
give each worker one thread per core it may use, e.g. `dask worker tcp://HOST:8786 --nthreads 1
--nworkers 4`: a match keeps one core busy.
"""

from __future__ import annotations

import os
import posixpath
import secrets
import tempfile
import time
from pathlib import Path

from robocon.formats.errors import RoboconError

MAX_INPUT_BYTES = 64 << 20     # a program folder larger than this is not sent with every match
CONNECT_TIMEOUT = 5.0          # seconds to reach the scheduler


class ClusterUnavailable(RoboconError):
    """The scheduler cannot be reached, or Dask is not installed: bad input (exit status 2)."""

    exit_status = 2


class InputsTooLarge(RoboconError):
    """A program's folder is too large to send with each match (exit status 2)."""

    exit_status = 2


def folder_snapshot(base_dir: Path, folder: str, skip: Path | None) -> dict[str, bytes | None]:
    """Every file (bytes) and folder (None) under base_dir/folder, by its path relative to
    base_dir in POSIX form; `skip` (the batch's output folder) is left out."""
    root = (Path(base_dir) / folder)
    skip = skip.resolve() if skip is not None else None
    out: dict[str, bytes | None] = {}
    total = 0
    for here, dirs, files in os.walk(root):
        here_path = Path(here)
        dirs[:] = sorted(d for d in dirs if skip is None or (here_path / d).resolve() != skip)
        rel_here = posixpath.normpath(posixpath.join(folder, here_path.relative_to(root).as_posix()))
        out[rel_here] = None
        for name in sorted(files):
            data = (here_path / name).read_bytes()
            total += len(data)
            if total > MAX_INPUT_BYTES:
                raise InputsTooLarge(f"{root}: its files are over {MAX_INPUT_BYTES >> 20} MB, too much to send "
                                     "to the cluster with every match; keep the robot programs in a folder of "
                                     "their own")
            out[posixpath.normpath(posixpath.join(rel_here, name))] = data
    return out


def match_inputs(match, skip: Path | None, cache: dict) -> dict[str, bytes | None]:
    """The files of every program folder of `match` (see folder_snapshot), shared through `cache`."""
    files: dict[str, bytes | None] = {}
    for robot in match.robots:
        folder = posixpath.dirname(posixpath.normpath(robot.program)) or "."
        key = (str(match.base_dir), folder)
        if key not in cache:
            cache[key] = folder_snapshot(match.base_dir, folder, skip)
        files.update(cache[key])
    return files


def lay_out(files: dict[str, bytes | None], tmp: Path, names_above: list[str]) -> Path:
    """Write `files` under `tmp`; return the base folder they are relative to. Paths climbing
    above it ("../x.py") land in folders named as they were (`names_above`, innermost last)."""
    up = max((_ups(rel) for rel in files), default=0)
    above = (names_above[-up:] if up else [])
    above = ["up"] * (up - len(above)) + above
    base = tmp.joinpath("inputs", *above)
    base.mkdir(parents=True, exist_ok=True)
    for rel, data in sorted(files.items(), key=lambda item: item[1] is not None):
        target = Path(os.path.normpath(base / rel))
        if data is None:
            target.mkdir(parents=True, exist_ok=True)
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
    return base


def _ups(rel: str) -> int:
    """How many folders `rel` climbs above its base first ("../../x.py": 2)."""
    parts, n = posixpath.normpath(rel).split("/"), 0
    while n < len(parts) and parts[n] == "..":
        n += 1
    return n


def record_task(task: dict) -> dict:
    """On a Dask worker: record one match from the inputs it carries; its file's bytes and
    result (or why nothing was recorded)."""
    import multiprocessing

    from robocon.engine.config import from_dict
    from robocon.supervisor import RecordingFailed, record

    # A Dask worker is a daemonic process (its nanny's child), and multiprocessing refuses to
    # start children from one; the recording's processes end with their match, never orphaned
    # (the recording process ends the match when its command line goes), so lift that flag.
    multiprocessing.current_process()._config["daemon"] = False
    with tempfile.TemporaryDirectory(prefix="robocon-task-") as tmp:
        base = lay_out(task["files"], Path(tmp), task["names_above"])
        match = from_dict(task["config"], base)
        out = Path(tmp) / "out"
        out.mkdir()
        try:
            got = record(match, out / task["name"], wall_limit=task["wall_limit"], memory_limit=task["memory_limit"])
        except RecordingFailed as exc:
            return {"error": str(exc)}
        return {"data": got.path.read_bytes(), "result": got.result.to_json()}


class DaskPool:
    """Matches as tasks on an existing Dask cluster; results written into the output folder here."""

    def __init__(self, client):
        self.client = client

    @classmethod
    def connect(cls, address: str, timeout: float = CONNECT_TIMEOUT) -> "DaskPool":
        try:
            from distributed import Client
        except ImportError:
            raise ClusterUnavailable("--scheduler needs Dask's distributed: pip install 'robocon[cluster]'") from None
        if "://" not in address:
            address = f"tcp://{address}"
        try:
            client = Client(address, timeout=timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ClusterUnavailable(f"{address}: cannot reach the Dask scheduler ({reason})") from None
        return cls(client)

    def close(self) -> None:
        try:
            self.client.close()
        except Exception:   # noqa: BLE001 - closing a client of a cluster that went away
            pass

    def run(self, todo, output: Path, wall_limit: float, memory_limit: int | None, on_outcome, signals) -> None:
        """Submit every planned match, write each file as it comes back, call on_outcome. After
        a Ctrl-C (signals.count) the matches not yet back are cancelled."""
        from robocon.engine.config import to_dict
        from robocon.formats.records import Result
        from robocon.workers import Outcome

        cache: dict = {}
        skip = output.absolute()
        tasks = []
        for p in todo:
            tasks.append((p.name, {"name": p.name, "config": to_dict(p.match), "files": match_inputs(p.match, skip, cache),
                                   "names_above": list(Path(p.match.base_dir).parts[1:]),
                                   "wall_limit": float(wall_limit), "memory_limit": memory_limit}))
        token = secrets.token_hex(4)
        futures = {self.client.submit(record_task, task, key=f"robocon-{token}-{i}", pure=False): name
                   for i, (name, task) in enumerate(tasks)}
        pending = dict(futures)
        while pending:
            if signals.count:
                self.client.cancel(list(pending))
                return
            finished = [f for f in pending if f.done()]
            if not finished:
                time.sleep(0.1)
                continue
            for future in finished:
                name = pending.pop(future)
                try:
                    got = future.result()
                except Exception as exc:   # noqa: BLE001 - the worker's failure is that match's row
                    on_outcome(Outcome(name, None, f"the cluster could not record it: {type(exc).__name__}: {exc}"))
                    continue
                if "error" in got:
                    on_outcome(Outcome(name, None, got["error"]))
                    continue
                path = output / name
                staging = output / f".{name}.{token}.receiving"
                staging.write_bytes(got["data"])
                os.replace(staging, path)
                on_outcome(Outcome(name, path, None, Result.from_json(got["result"])))
