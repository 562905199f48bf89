"""summarize: the JSON summary of a match file (SPEC section 8), shared by `record --json` and `info`."""

from __future__ import annotations

from typing import Any

from .reader import MatchLog
from .records import EventKind, Result, RobotOutcome, RobotStatus, Status
from .units import MATCH_SECONDS, TEAMS

# The summary's status of a file cut off before its result (else the result's records.Status).
TRUNCATED = "truncated"


def match_seed(log: MatchLog) -> int:
    """The match seed, from the inputs."""
    config = log.inputs.get("config") or {}
    return int(log.inputs.get("seed", config.get("seed", 0)))


def match_duration(log: MatchLog) -> float:
    """The match length asked for (seconds), from the inputs."""
    return float((log.inputs.get("config") or {}).get("duration", MATCH_SECONDS))


def final_robots(log: MatchLog) -> tuple[RobotOutcome, ...]:
    """How each robot ended: the result's, or, in a file without one, rebuilt from the lifecycle
    events (no finished or crashed event means still running)."""
    if log.result is not None:
        return log.result.robots
    robots = {r.zone: RobotOutcome(r.zone, r.program) for r in log.scene.robots}
    for event in log.events:
        robot = robots.get(event.zone)
        if robot is None or robot.status != RobotStatus.RUNNING:
            continue
        if event.kind == EventKind.FINISHED:
            robots[event.zone] = RobotOutcome(robot.zone, robot.program, RobotStatus.FINISHED,
                                              event.data.get("exit_code", 0))
        elif event.kind == EventKind.CRASHED:
            robots[event.zone] = RobotOutcome(robot.zone, robot.program, RobotStatus.CRASHED, error=event.error)
    return tuple(robots[zone] for zone in sorted(robots))


def summarize_result(result: Result, seed: int, duration: float) -> dict:
    """summarize() of a whole file from its result record alone (what `robocon record` knows
    once the file is finished, without reading the file back): the same dict."""
    out: dict[str, Any] = {"seed": int(seed), "duration": float(duration)}
    out["scores"] = {str(team): int(result.scores.get(team, 0)) for team in TEAMS}
    out["breakdown"] = [item.to_json() for item in result.breakdown]
    out["robots"] = [robot.summary() for robot in result.robots]
    if result.status != Status.COMPLETE:
        out["recorded_until"] = float(result.recorded_until)
        out["complete"] = False
    out["status"] = str(result.status)
    if result.abort is not None:
        out["abort"] = result.abort.to_json()
    return out


def summarize(log: MatchLog) -> dict:
    """{"seed", "duration", "scores", "breakdown", "robots", "status"} plus "recorded_until" and
    "complete": false when the match file ends early (truncated, interrupted or aborted)."""
    out: dict[str, Any] = {"seed": match_seed(log), "duration": match_duration(log)}
    result = log.result
    scores = result.scores if result is not None else (log.scores[-1].scores if log.scores else {})
    out["scores"] = {str(team): int(scores.get(team, 0)) for team in TEAMS}
    out["breakdown"] = [item.to_json() for item in result.breakdown] if result is not None else []
    out["robots"] = [robot.summary() for robot in final_robots(log)]
    if not log.complete:
        out["recorded_until"] = float(log.recorded_until)
        out["complete"] = False
    out["status"] = TRUNCATED if log.truncated or result is None else str(result.status)
    if result is not None and result.abort is not None:
        out["abort"] = result.abort.to_json()
    return out
