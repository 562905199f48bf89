"""The simulation process that `robocon record` supervises.

    python -P -m robocon.engine.worker   < job.json

The job (JSON on stdin) holds the resolved match config, its base folder, the output path and
the limits. The worker runs the match and reports to its supervisor through a pipe (file
descriptor `msg_fd`): JSON lines {"prints": [...]}, {"progress": [done, total]} and, at the end,
{"done": {"path", "result"}}. It also keeps a heartbeat (turn counter, robot in its turn) in a small shared
file, and dumps its Python stack to `dump` on SIGUSR1, so that the supervisor can name the line
of a robot stuck in one long call before it ends the recording (the wall-clock backstop).
"""

from __future__ import annotations

import ctypes
import faulthandler
import json
import mmap
import os
import resource
import signal
import sys
from pathlib import Path

HEARTBEAT_BYTES = 16


def _memory_limit(extra_bytes: int) -> None:
    """Cap the address space at what the process uses now plus `extra_bytes`: a program that
    allocates without end gets a MemoryError instead of taking the machine down."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmSize:"):
                used = int(line.split()[1]) * 1024
                break
        else:
            return
    limit = used + extra_bytes
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def main() -> int:
    job = json.loads(sys.stdin.read())
    out = os.fdopen(job["msg_fd"], "w", buffering=1)

    def send(obj):
        out.write(json.dumps(obj) + "\n")

    dump = open(job["dump"], "w")
    faulthandler.register(signal.SIGUSR1, file=dump, all_threads=False)
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))

    hb_file = open(job["heartbeat"], "r+b")
    hb_map = mmap.mmap(hb_file.fileno(), HEARTBEAT_BYTES)
    heartbeat = (ctypes.c_int64 * 2).from_buffer(hb_map)

    from robocon.engine.config import from_dict
    from robocon.engine.match import run_match

    match = from_dict(job["config"], Path(job["base_dir"]))
    if job.get("memory_limit"):
        _memory_limit(int(job["memory_limit"]))

    on_print = (lambda lines: send({"prints": lines})) if job.get("prints") else None
    outcome = run_match(
        match, job["output"],
        on_print=on_print,
        on_progress=lambda done, total: send({"progress": [done, total]}),
        should_stop=lambda: bool(stop),
        wall_limit=job.get("wall_limit", 10.0),
        heartbeat=heartbeat,
        pace=job.get("pace"),
    )
    send({"done": {"path": str(outcome.path), "result": outcome.result.to_json()}})
    out.flush()
    del heartbeat
    return 0


if __name__ == "__main__":
    sys.exit(main())
