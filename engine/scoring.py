"""Gold Rush scoring (SPEC section 2): pure functions over plain data.

The engine supplies the geometry (token and robot footprints, zone rectangles) and the contacts
("controlled" pairs); this module turns them into the four team scores and a breakdown of which
token scored what for whom. No pymunk, no I/O, no state between calls.

Conventions:
- a zone rectangle is ``(x_min, y_min, x_max, y_max)`` in metres; zone index == team;
- footprint corners are a ``(4, 2)`` array of (x, y) in metres, in order around the shape
  (either direction);
- comparisons with a zone boundary allow ``EPS`` (1 nm) so that corners computed with rounding
  error (``cos(90 deg)`` is not exactly 0) land on the boundary side the geometry means.
"""

from __future__ import annotations

import math
from typing import Collection, Iterable, Mapping, NamedTuple, Sequence

import numpy as np

from robocon.formats.records import BreakdownItem, ChangeReason, ScoreChange, ScoredFor
from robocon.formats.units import TEAMS, token_owner

NUM_TEAMS = len(TEAMS)
EPS = 1e-9

# Points as (ore, own team's gold, another team's gold), from the SPEC 2 table.
_POINTS = {ScoredFor.CONTROL: (1, 3, -1), ScoredFor.ZONE: (5, 7, -2)}
LEFT_ZONE_POINTS = 1


class TokenState(NamedTuple):
    """A token as scoring sees it: its marker code and its footprint on the floor."""

    code: int
    corners: np.ndarray  # (4, 2) footprint corners, metres


class RobotState(NamedTuple):
    """A robot as scoring sees it: its zone (== team) and its footprint on the floor."""

    zone: int
    corners: np.ndarray  # (4, 2) footprint corners, metres


class Candidate(NamedTuple):
    """One way a token could score: ``points`` for ``team``, by ``kind`` ("control" or "zone")."""

    team: int
    points: int
    kind: str


class TokenScoring(NamedTuple):
    """How one token stands for scoring at a moment: the zone it lies fully in (None if none), the
    teams whose robots control it (ascending), and what it scores (None: nothing)."""

    zone: int | None
    by: tuple[int, ...]
    item: BreakdownItem | None


class ScoreResult(NamedTuple):
    """Scores of all four teams and the entries that make them up.

    ``breakdown`` holds BreakdownItems: first one per token that has
    a candidate, by ascending code ("void" entries have team None and points 0), then one
    "left zone" entry per team that left its zone, by ascending team (code None).
    ``tokens`` says how every token stood (code -> TokenScoring), for `changes`.
    """

    scores: dict[int, int]
    breakdown: list[BreakdownItem]
    tokens: Mapping[int, TokenScoring] = {}


NOTHING_SCORED = ScoreResult({team: 0 for team in TEAMS}, [], {})
_NO_TOKEN = TokenScoring(None, (), None)


def token_points(code: int, team: int, kind: str) -> int:
    """Points ``team`` gets for token ``code`` by ``kind`` ("control" or "zone"), per the table."""
    _check_team(team, "team")
    try:
        ore, own, fools = _POINTS[kind]
    except KeyError:
        raise ValueError(f"kind must be {str(ScoredFor.CONTROL)!r} or {str(ScoredFor.ZONE)!r}, not {kind!r}") from None
    owner = token_owner(code)
    if owner is None:
        return ore
    return own if owner == team else fools


def token_candidates(code: int, in_zone: int | None, controllers: Collection[int]) -> list[Candidate]:
    """Every way token ``code`` could score, before the once-only and void rules are applied.

    ``in_zone`` is the zone the token lies fully in (None if none); ``controllers`` the teams whose
    robots control it. Order: the zone candidate first, then one control candidate per team,
    ascending.
    """
    found = []
    if in_zone is not None:
        found.append(Candidate(in_zone, token_points(code, in_zone, ScoredFor.ZONE), ScoredFor.ZONE))
    for team in sorted(set(controllers)):
        found.append(Candidate(team, token_points(code, team, ScoredFor.CONTROL), ScoredFor.CONTROL))
    return found


def resolve_token(code: int, in_zone: int | None, controllers: Collection[int]) -> BreakdownItem | None:
    """The breakdown entry of one token, or None if it has no candidate.

    Two or more controlling robots void the token; otherwise the candidate with the largest
    absolute value wins (the table allows no ties; on one the earlier candidate would win).
    """
    controllers = set(controllers)
    if len(controllers) >= 2:
        return BreakdownItem(code, None, 0, ScoredFor.VOID)
    found = token_candidates(code, in_zone, controllers)
    if not found:
        return None
    best = max(found, key=lambda c: abs(c.points))  # max keeps the first of equals
    return BreakdownItem(code, best.team, best.points, best.kind)


def outside_zone(robot_corners: np.ndarray, zone_rect: Sequence[float]) -> bool:
    """True if the convex footprint has no point in common with ``zone_rect``.

    Separating-axis test over the rectangle's axes (x, y) and the footprint's edge normals.
    Touching the boundary is not outside. Pure-Python floats: it runs per robot per physics step.
    """
    x_min, y_min, x_max, y_max = _check_rect(zone_rect)
    pts = _points(robot_corners)
    lo_x, hi_x, lo_y, hi_y = x_min - EPS, x_max + EPS, y_min - EPS, y_max + EPS
    for x, y in pts:
        if lo_x <= x <= hi_x and lo_y <= y <= hi_y:
            return False  # a corner in the zone: overlap (the usual case while at the start)
    xs = [p[0] for p in pts]
    ys = [p[1] for p in pts]
    if max(xs) < lo_x or min(xs) > hi_x or max(ys) < lo_y or min(ys) > hi_y:
        return True
    cx, cy = (x_min + x_max) / 2, (y_min + y_max) / 2
    hx, hy = (x_max - x_min) / 2, (y_max - y_min) / 2
    n = len(pts)
    for i in range(n):
        ax, ay = pts[i]
        bx, by = pts[(i + 1) % n]
        nx, ny = ay - by, bx - ax
        length = math.hypot(nx, ny)
        if length == 0.0:
            continue
        nx /= length
        ny /= length
        proj = [x * nx + y * ny for x, y in pts]
        centre = cx * nx + cy * ny
        half = hx * abs(nx) + hy * abs(ny)
        if max(proj) < centre - half - EPS or min(proj) > centre + half + EPS:
            return True
    return False


def teams_outside(robots: Iterable[RobotState], zone_rects: Sequence[Sequence[float]]) -> list[int]:
    """Teams whose robot is, right now, entirely outside its own zone (ascending).

    The engine keeps the union of these over the match and passes it to ``score`` as ``left_zone``.
    """
    rects = _check_rects(zone_rects)
    return sorted(r.zone for r in robots if outside_zone(r.corners, rects[_check_team(r.zone, "robot zone")]))


def zones_holding(tokens: Sequence[TokenState], zone_rects: Sequence[Sequence[float]]) -> list[int | None]:
    """For each token, the zone it lies fully in (boundary inclusive), or None.

    Vectorised over all tokens and zones at once, since scoring runs every 0.25 s of the match.
    Zones do not overlap; if given rectangles that do, the lowest zone index is chosen.
    """
    rects = np.asarray(_check_rects(zone_rects), dtype=float)  # (Z, 4)
    if len(tokens) == 0:
        return []
    corners = np.asarray([t.corners for t in tokens], dtype=float)
    if corners.shape[1:] != (4, 2):
        raise ValueError(f"token corners must be (4, 2) arrays, got shape {corners.shape[1:]}")
    x = corners[:, None, :, 0]  # (N, 1, 4)
    y = corners[:, None, :, 1]
    inside = (
        (x >= rects[:, 0, None] - EPS) & (x <= rects[:, 2, None] + EPS)
        & (y >= rects[:, 1, None] - EPS) & (y <= rects[:, 3, None] + EPS)
    ).all(axis=2)  # (N, Z)
    first = inside.argmax(axis=1).tolist()
    held = inside.any(axis=1).tolist()
    return [z if h else None for z, h in zip(first, held)]


def score(
    tokens: Sequence[TokenState],
    zone_rects: Sequence[Sequence[float]],
    touching: Iterable[tuple[int, int]],
    left_zone: Iterable[int],
) -> ScoreResult:
    """Score a moment of the match (SPEC 2).

    ``touching``: (robot zone, token code) pairs, each a robot controlling a token (duplicates are
    harmless). ``left_zone``: teams whose robot has at some moment been entirely outside its own
    zone. Token codes must be unique; a pair naming a code not in ``tokens`` is an error.
    """
    codes = [t.code for t in tokens]
    for code in codes:
        token_owner(code)  # validates the code
    if len(set(codes)) != len(codes):
        dupes = sorted({c for c in codes if codes.count(c) > 1})
        raise ValueError(f"token codes must be unique; repeated: {dupes}")
    known = set(codes)

    controllers: dict[int, set[int]] = {}
    for team, code in touching:
        _check_team(team, "robot zone in touching")
        if code not in known:
            raise ValueError(f"touching names token {code!r}, which is not among the tokens")
        controllers.setdefault(code, set()).add(team)

    left = sorted({_check_team(team, "team in left_zone") for team in left_zone})

    scores = {team: 0 for team in TEAMS}
    breakdown = []
    states = {}
    holding = zones_holding(tokens, zone_rects)
    for code, in_zone in sorted(zip(codes, holding), key=lambda pair: pair[0]):
        by = controllers.get(code, ())
        entry = resolve_token(code, in_zone, by)
        states[code] = TokenScoring(in_zone, tuple(sorted(by)), entry)
        if entry is None:
            continue
        breakdown.append(entry)
        if entry.team is not None:
            scores[entry.team] += entry.points
    for team in left:
        breakdown.append(BreakdownItem(None, team, LEFT_ZONE_POINTS, ScoredFor.LEFT_ZONE))
        scores[team] += LEFT_ZONE_POINTS
    return ScoreResult(scores, breakdown, states)


def changes(t_ns: int, before: ScoreResult, after: ScoreResult) -> list[ScoreChange]:
    """Why the score changed from sample `before` to sample `after` (taken at t_ns): a ScoreChange
    for every token whose breakdown item differs, by ascending code, then one per team whose
    left-zone point is new, by ascending team. Use NOTHING_SCORED before the first sample."""
    out = []
    for code in sorted(after.tokens):
        was, now = before.tokens.get(code, _NO_TOKEN), after.tokens[code]
        if was.item == now.item:
            continue
        why = []
        if was.zone != now.zone:
            if was.zone is not None:
                why.append(ChangeReason.LEFT_ZONE)
            if now.zone is not None:
                why.append(ChangeReason.ENTERED_ZONE)
        if set(now.by) - set(was.by):
            why.append(ChangeReason.CONTROL_GAINED)
        if set(was.by) - set(now.by):
            why.append(ChangeReason.CONTROL_LOST)
        if now.item is not None and now.item.kind == ScoredFor.VOID:
            why.append(ChangeReason.VOIDED)
        out.append(ScoreChange(t_ns, code, was.item, now.item, tuple(why), now.zone, was.zone, now.by, was.by))
    had = {item.team for item in before.breakdown if item.kind == ScoredFor.LEFT_ZONE}
    for item in after.breakdown:
        if item.kind == ScoredFor.LEFT_ZONE and item.team not in had:
            out.append(ScoreChange(t_ns, None, None, item, (ChangeReason.LEFT_ZONE_POINT,)))
    return out


def _check_team(team: int, what: str) -> int:
    if isinstance(team, bool) or not isinstance(team, (int, np.integer)) or not 0 <= team < NUM_TEAMS:
        raise ValueError(f"{what} must be an int 0-{NUM_TEAMS - 1}, not {team!r}")
    return int(team)


def _check_rect(rect: Sequence[float]) -> tuple[float, float, float, float]:
    x_min, y_min, x_max, y_max = (float(v) for v in rect)
    if not (x_min <= x_max and y_min <= y_max):
        raise ValueError(f"zone rectangle must be (x_min, y_min, x_max, y_max), got {tuple(rect)}")
    return x_min, y_min, x_max, y_max


def _check_rects(rects: Sequence[Sequence[float]]) -> list[tuple[float, float, float, float]]:
    if len(rects) != NUM_TEAMS:
        raise ValueError(f"need {NUM_TEAMS} zone rectangles (one per team), got {len(rects)}")
    return [_check_rect(r) for r in rects]


def _points(corners) -> list[tuple[float, float]]:
    if isinstance(corners, np.ndarray):
        if corners.ndim != 2 or corners.shape[0] < 3 or corners.shape[1] != 2:
            raise ValueError(f"footprint corners must be an (N >= 3, 2) array, got {corners.shape}")
        return corners.astype(float, copy=False).tolist()
    pts = [(float(p[0]), float(p[1])) for p in corners]
    if len(pts) < 3 or any(len(p) != 2 for p in corners):
        raise ValueError("footprint corners must be an (N >= 3, 2) sequence of (x, y)")
    return pts
