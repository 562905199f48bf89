"""summarize: the JSON summary of a match file (SPEC section 8), shared by `record --json` and `info`."""

from __future__ import annotations

from typing import Any, Mapping

from .reader import MatchLog
from .units import MATCH_SECONDS, TEAMS


def _scores(scores: Mapping[Any, Any]) -> dict[str, int]:
    """All four teams, keys "0".."3", int points (missing teams score 0)."""
    by_team = {int(k): int(v) for k, v in scores.items()}
    return {str(team): by_team.get(team, 0) for team in TEAMS}


def _robot_from_result(robot: Mapping[str, Any]) -> dict:
    out = dict(robot)
    out.setdefault("status", "running")
    out.setdefault("error", None)
    if out["status"] != "finished":
        out.pop("exit_code", None)
    return out


def _robots_from_events(log: MatchLog) -> list[dict]:
    """Robot statuses rebuilt from the lifecycle events: no finished/crashed event means running."""
    robots = {}
    for robot in log.scene.get("robots", []):
        zone = int(robot["zone"])
        robots[zone] = {"zone": zone, "program": robot.get("program"), "status": "running", "error": None}
    for event in log.events:
        robot = robots.get(event.zone)
        if robot is None or robot["status"] != "running":
            continue
        if event.kind == "finished":
            robot["status"] = "finished"
            robot["exit_code"] = event.data.get("exit_code", 0)
        elif event.kind == "crashed":
            robot["status"] = "crashed"
            robot["error"] = event.data.get("error")
    return [robots[zone] for zone in sorted(robots)]


def summarize(log: MatchLog) -> dict:
    """{"seed", "duration", "scores", "breakdown", "robots", "status"} plus "recorded_until" and
    "complete": false when the match file ends early (truncated, interrupted or aborted)."""
    config = log.inputs.get("config") or {}
    seed = log.inputs.get("seed", config.get("seed", 0))
    out: dict[str, Any] = {
        "seed": int(seed),
        "duration": float(config.get("duration", MATCH_SECONDS)),
    }
    result = log.result
    if isinstance(result, dict):
        out["scores"] = _scores(result.get("scores") or {})
        out["breakdown"] = list(result.get("breakdown") or [])
        out["robots"] = [_robot_from_result(r) for r in result.get("robots") or []]
        status = "truncated" if log.truncated else str(result.get("status", "complete"))
    else:
        out["scores"] = _scores(log.scores[-1][1] if log.scores else {})
        out["breakdown"] = []
        out["robots"] = _robots_from_events(log)
        status = "truncated"
    if not log.complete:
        out["recorded_until"] = float(log.recorded_until)
        out["complete"] = False
    out["status"] = status
    if isinstance(result, dict) and result.get("abort"):
        out["abort"] = result["abort"]
    return out
