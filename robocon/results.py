"""robocon batch, what comes out: a row per match, results.csv and results.json, the summary.

A row is read from the match file itself (formats.summary, what `robocon info --json` shows), so
the table says what the files say, however and wherever they were recorded; a match that
recorded complete is summarised from the result its recording reported instead (what `robocon
record --json` shows, the same summary), which saves reading every file back. `resumable` tells
whether a file already in the output folder is that planned match, finished, from the same
inputs (config, program sources and data files, robocon version), so `--resume` can keep it.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import statistics
from collections import defaultdict
from pathlib import Path

import robocon
from robocon.engine.config import MatchConfig, to_dict
from robocon.formats.reader import MatchFileError, MatchLog, read_match_bytes
from robocon.formats.records import Result, RobotStatus, Status
from robocon.formats.summary import summarize, summarize_result
from robocon.formats.units import TEAMS

CSV_NAME = "results.csv"
JSON_NAME = "results.json"
FAILED = "failed"       # a row's status when nothing was recorded


def _error_text(error: dict | None) -> str:
    if not error:
        return ""
    where = f" at {error['file']}:{error['line']}" if error.get("file") else ""
    message = f": {error['message']}" if error.get("message") else ""
    return f"{error.get('type', 'Error')}{where}{message}"


def row_from_file(name: str, data: bytes, log: MatchLog | None = None) -> dict:
    """The table row of a match file's bytes (its name in the output folder)."""
    if log is None:
        log = read_match_bytes(data, name, essentials_only=True)
    summary = summarize(log)
    return _row(name, data, summary, float(summary.get("recorded_until", log.recorded_until)))


def row_from_result(name: str, data: bytes, result: Result, seed: int, duration: float) -> dict:
    """The table row of a match file that its recording finished complete, from the result the
    recording reported (formats.summary.summarize_result: the summary of the file, without
    reading it back); row_from_file of the same bytes gives the same row."""
    if result.status != Status.COMPLETE:
        raise ValueError("only a complete recording's row comes from its result; read the file")
    return _row(name, data, summarize_result(result, seed, duration), float(result.recorded_until))


def _row(name: str, data: bytes, summary: dict, recorded_until: float) -> dict:
    breakdown: dict[str, dict[str, int]] = {str(t): {} for t in TEAMS}
    for item in summary["breakdown"]:
        if item["team"] is not None:
            per = breakdown[str(item["team"])]
            per[item["for"]] = per.get(item["for"], 0) + int(item["points"])
    robots = summary["robots"]
    abort = summary.get("abort")
    return {
        "file": name,
        "sha256": hashlib.sha256(data).hexdigest(),
        "seed": summary["seed"],
        "duration": summary["duration"],
        "status": summary["status"],
        "recorded_until": recorded_until,
        "zones": {str(r["zone"]): r["program"] for r in robots},
        "programs": sorted({r["program"] for r in robots}),
        "scores": summary["scores"],
        "breakdown": breakdown,
        "robots": robots,
        "abort": abort.get("message") if isinstance(abort, dict) else None,
        "abort_zone": abort.get("zone") if isinstance(abort, dict) else None,
        "error": None,
    }


def failed_row(name: str, match: MatchConfig, error: str) -> dict:
    """The row of a match that recorded nothing (its recording failed)."""
    return {"file": None, "sha256": None, "seed": match.seed, "duration": match.duration, "status": FAILED,
            "recorded_until": 0.0, "zones": {str(r.zone): r.program for r in match.robots},
            "programs": sorted({r.program for r in match.robots}), "scores": {str(t): 0 for t in TEAMS},
            "breakdown": {str(t): {} for t in TEAMS},
            "robots": [{"zone": r.zone, "program": r.program, "status": None, "error": None} for r in match.robots],
            "abort": None, "abort_zone": None, "error": error, "name": name}


def resumable(path: Path, match: MatchConfig) -> dict | None:
    """The row of the file at `path` if it is `match`, finished (complete, or aborted by its own
    robots or limits: not interrupted, not truncated), recorded from the same inputs as the
    disk holds now; else None (it is recorded again)."""
    try:
        data = path.read_bytes()
        log = read_match_bytes(data, path.name, essentials_only=True)
    except (OSError, MatchFileError):
        return None
    if log.result is None or log.truncated or log.result.status == Status.INTERRUPTED:
        return None
    if log.inputs.get("version") != robocon.__version__:
        return None
    if json.loads(json.dumps(log.inputs.get("config"))) != json.loads(json.dumps(to_dict(match))):
        return None
    base = Path(match.base_dir)
    for rel, text in log.sources.items():
        try:
            if (base / rel).read_text(encoding="utf-8") != text:
                return None
        except (OSError, UnicodeDecodeError):
            return None
    for rel, found in log.files.items():
        real = base / rel
        try:
            now = sorted(os.listdir(real)) if real.is_dir() else real.read_bytes()
        except OSError:
            return None
        if now != found:
            return None
    return row_from_file(path.name, data, log)


# -- the table ----------------------------------------------------------------------------------------

def csv_header() -> list[str]:
    head = ["file", "sha256", "seed", "duration", "status", "recorded_until", "abort", "error"]
    for t in TEAMS:
        head += [f"zone{t}_program", f"zone{t}_score", f"zone{t}_status", f"zone{t}_exit_code",
                 f"zone{t}_error", f"zone{t}_breakdown"]
    return head


def csv_row(row: dict) -> dict:
    out = {k: row.get(k) for k in ("file", "sha256", "seed", "duration", "status", "recorded_until", "abort", "error")}
    robots = {str(r["zone"]): r for r in row["robots"]}
    for t in TEAMS:
        robot = robots.get(str(t))
        out[f"zone{t}_program"] = robot["program"] if robot else ""
        out[f"zone{t}_score"] = row["scores"][str(t)]
        out[f"zone{t}_status"] = (robot["status"] or "") if robot else ""
        out[f"zone{t}_exit_code"] = robot.get("exit_code", "") if robot else ""
        out[f"zone{t}_error"] = _error_text(robot.get("error")) if robot else ""
        out[f"zone{t}_breakdown"] = "; ".join(f"{why} {points:+d}" for why, points in
                                              sorted(row["breakdown"][str(t)].items()))
    return {k: ("" if v is None else v) for k, v in out.items()}


def write_table(folder: Path, rows: list[dict]) -> None:
    """results.csv and results.json in `folder`, rows in the batch's order; each written whole
    to a temporary name first, so a reader never sees half a table."""
    rows = [{k: v for k, v in row.items() if k != "name"} for row in rows]
    text = json.dumps({"robocon": robocon.__version__, "matches": rows}, indent=1) + "\n"
    _write_atomic(folder / JSON_NAME, text)
    tmp = folder / f".{CSV_NAME}.tmp"
    with open(tmp, "w", newline="", encoding="utf-8") as file:
        writer = csv.DictWriter(file, fieldnames=csv_header())
        writer.writeheader()
        for row in rows:
            writer.writerow(csv_row(row))
    os.replace(tmp, folder / CSV_NAME)


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


# -- the summary ----------------------------------------------------------------------------------------

def summary_text(rows: list[dict]) -> str:
    """Per program: matches, mean and spread (standard deviation) of its score, wins (the top
    score alone), crashes, and its mean score in each zone."""
    scores: dict[str, list[int]] = defaultdict(list)
    by_zone: dict[str, dict[int, list[int]]] = defaultdict(lambda: defaultdict(list))
    wins: dict[str, int] = defaultdict(int)
    crashes: dict[str, int] = defaultdict(int)
    failed = 0
    for row in rows:
        if row["status"] == FAILED:
            failed += 1
            continue
        points = {int(z): int(s) for z, s in row["scores"].items()}
        for robot in row["robots"]:
            program, zone = robot["program"], int(robot["zone"])
            mine = points[zone]
            scores[program].append(mine)
            by_zone[program][zone].append(mine)
            if all(mine > points[r["zone"]] for r in row["robots"] if r["zone"] != zone):
                wins[program] += 1 if len(row["robots"]) > 1 else 0
            if robot["status"] == RobotStatus.CRASHED or row.get("abort_zone") == zone:
                crashes[program] += 1
    width = max([len(p) for p in scores] + [7])
    lines = [f"{'program':<{width}}  {'robots':>6}  {'mean':>6}  {'sd':>5}  {'wins':>4}  {'crashes':>7}  "
             + "  ".join(f"{'zone ' + str(t):>6}" for t in TEAMS)]
    for program in sorted(scores):
        s = scores[program]
        sd = statistics.pstdev(s) if len(s) > 1 else 0.0
        zones = "  ".join(f"{statistics.fmean(by_zone[program][t]):>6.2f}" if by_zone[program][t] else f"{'-':>6}"
                          for t in TEAMS)
        lines.append(f"{program:<{width}}  {len(s):>6}  {statistics.fmean(s):>6.2f}  {sd:>5.2f}  "
                     f"{wins[program]:>4}  {crashes[program]:>7}  {zones}")
    if failed:
        lines.append(f"{failed} match(es) recorded nothing (see the error column)")
    return "\n".join(lines)

