"""Tests of robocon.engine.scoring against SPEC section 2, with every number worked out by hand."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import STANDARD
from robocon.formats.records import BreakdownItem, ScoreChange
from robocon.formats.units import token_owner
from robocon.engine.scoring import (
    NOTHING_SCORED,
    Candidate,
    RobotState,
    TokenState,
    changes,
    outside_zone,
    resolve_token,
    score,
    teams_outside,
    token_candidates,
    token_points,
    zones_holding,
)

# Standard arena, (x_min, y_min, x_max, y_max): 6 m square, zones 2 m x 0.5 m centred on each wall.
ZONES = [
    (-3.0, -1.0, -2.5, 1.0),  # 0 west
    (-1.0, 2.5, 1.0, 3.0),    # 1 north
    (2.5, -1.0, 3.0, 1.0),    # 2 east
    (-1.0, -3.0, 1.0, -2.5),  # 3 south
]
TOKEN = 0.11  # token side, m
ROBOT_LENGTH, ROBOT_WIDTH = 0.40, 0.30

# The spec's owner list, written out rather than computed: 42-44 team 0, 45-47 team 1, ...
OWNER = {42: 0, 43: 0, 44: 0, 45: 1, 46: 1, 47: 1, 48: 2, 49: 2, 50: 2, 51: 3, 52: 3, 53: 3}



def box(cx, cy, length, width, heading_deg=0.0):
    """Corners of a length x width rectangle centred at (cx, cy), length along the heading."""
    h = math.radians(heading_deg)
    c, s = math.cos(h), math.sin(h)
    local = [(-length / 2, -width / 2), (length / 2, -width / 2),
             (length / 2, width / 2), (-length / 2, width / 2)]
    return np.array([(cx + x * c - y * s, cy + x * s + y * c) for x, y in local])


def tok(code, x, y, heading=0.0):
    return TokenState(code, box(x, y, TOKEN, TOKEN, heading))


def robot(zone, x, y, heading=0.0):
    return RobotState(zone, box(x, y, ROBOT_LENGTH, ROBOT_WIDTH, heading))


def entry(code, team, points, kind):
    return BreakdownItem(code, team, points, kind)


# ---------------------------------------------------------------- the worked example of SPEC 2

def test_worked_example():
    # Zone 0 is x in [-3, -2.5]; tokens at x = -2.75 span x in [-2.805, -2.695] (or about +-0.078
    # when turned 45 deg), all well inside, and every y below is within [-0.92, 0.92].
    moved = {
        32: tok(32, -2.75, 0.5),
        42: tok(42, -2.75, -0.5, 30),
        45: tok(45, -2.75, 0.0, 45),
        48: tok(48, -2.75, -0.2),
        51: tok(51, -2.75, 0.8, 10),
    }
    # The other 16 tokens stay where the standard layout puts them, far from every zone.
    tokens = [moved.get(code) or tok(code, *xy) for code, xy in sorted(STANDARD.items())]
    result = score(tokens, ZONES, touching=[(2, 48)], left_zone=[2])
    # Team 0: ore 32 in zone +5, own gold 42 +7, fool's gold 45 (team 1's) -2, 51 (team 3's) -2 = 8.
    # 48 is team 2's gold: zone 0 would give -2 to team 0, control by robot 2 gives +3 to team 2;
    # |+3| > |-2| so team 2 gets 3, plus 1 for leaving its zone = 4.
    assert result.scores == {0: 8, 1: 0, 2: 4, 3: 0}
    assert result.breakdown == [
        entry(32, 0, 5, "zone"),
        entry(42, 0, 7, "zone"),
        entry(45, 0, -2, "zone"),
        entry(48, 2, 3, "control"),
        entry(51, 0, -2, "zone"),
        entry(None, 2, 1, "left zone"),
    ]


def test_scores_always_list_all_four_teams():
    # Standard layout at the start: nothing in a zone, nothing touched, nobody out.
    result = score([tok(c, *xy) for c, xy in STANDARD.items()], ZONES, [], [])
    assert result.scores == {0: 0, 1: 0, 2: 0, 3: 0}
    assert list(result.scores) == [0, 1, 2, 3]
    assert result.breakdown == []
    assert score([], ZONES, [], []).scores == {0: 0, 1: 0, 2: 0, 3: 0}


# ---------------------------------------------------------------- every row of the table

def zone_centre(team):
    x_min, y_min, x_max, y_max = ZONES[team]
    return (x_min + x_max) / 2, (y_min + y_max) / 2


@pytest.mark.parametrize("team", range(4))
@pytest.mark.parametrize("code", range(32, 42))
def test_ore(team, code):
    # Ore: +1 controlled, +5 fully in a zone, whichever team.
    assert token_points(code, team, "control") == 1
    assert token_points(code, team, "zone") == 5
    controlled = score([tok(code, 0.3, -0.2)], ZONES, [(team, code)], [])
    assert controlled.scores[team] == 1 and sum(controlled.scores.values()) == 1
    assert controlled.breakdown == [entry(code, team, 1, "control")]
    zoned = score([tok(code, *zone_centre(team), 20)], ZONES, [], [])
    assert zoned.scores[team] == 5 and sum(zoned.scores.values()) == 5
    assert zoned.breakdown == [entry(code, team, 5, "zone")]


@pytest.mark.parametrize("team", range(4))
@pytest.mark.parametrize("code", range(42, 54))
def test_gold(team, code):
    # Own gold: +3 controlled, +7 in zone; another team's (fool's) gold: -1 controlled, -2 in zone.
    own = OWNER[code] == team
    assert token_owner(code) == OWNER[code]
    ctrl, zone = (3, 7) if own else (-1, -2)
    assert token_points(code, team, "control") == ctrl
    assert token_points(code, team, "zone") == zone
    controlled = score([tok(code, -0.4, 1.1)], ZONES, [(team, code)], [])
    assert controlled.scores == {t: (ctrl if t == team else 0) for t in range(4)}
    assert controlled.breakdown == [entry(code, team, ctrl, "control")]
    zoned = score([tok(code, *zone_centre(team), -35)], ZONES, [], [])
    assert zoned.scores == {t: (zone if t == team else 0) for t in range(4)}
    assert zoned.breakdown == [entry(code, team, zone, "zone")]


def test_bad_codes_do_not_score():
    with pytest.raises(ValueError):
        score([tok(23, 0, 0)], ZONES, [], [])


# ---------------------------------------------------------------- once only, largest |value|

@pytest.mark.parametrize("code, zone, toucher, expected", [
    # ore in zone 3 touched by robot 1: zone +5 (team 3) vs control +1 (team 1) -> team 3 gets 5
    (35, 3, 1, entry(35, 3, 5, "zone")),
    # ore in zone 0 touched by its own robot 0: +5 vs +1 -> 5, counted once, not 6
    (32, 0, 0, entry(32, 0, 5, "zone")),
    # team 0's gold in zone 0 touched by robot 1: zone +7 (team 0) vs control -1 (team 1) -> +7
    (42, 0, 1, entry(42, 0, 7, "zone")),
    # team 1's gold in zone 0 touched by robot 0: zone -2 vs control -1, both team 0 -> -2
    (45, 0, 0, entry(45, 0, -2, "zone")),
    # team 1's gold in zone 3 touched by robot 1: zone -2 (team 3) vs control +3 (team 1) -> +3
    (46, 3, 1, entry(46, 1, 3, "control")),
    # team 3's gold in zone 3 touched by robot 2: zone +7 (team 3) vs control -1 (team 2) -> +7
    (52, 3, 2, entry(52, 3, 7, "zone")),
])
def test_token_scores_once_for_largest_absolute_value(code, zone, toucher, expected):
    result = score([tok(code, *zone_centre(zone))], ZONES, [(toucher, code)], [])
    assert result.breakdown == [expected]
    assert result.scores == {t: (expected.points if t == expected.team else 0) for t in range(4)}


def test_token_candidates_lists_everything_in_order():
    # 48 (team 2's gold) fully in zone 0 and controlled by robots 3 and 2.
    assert token_candidates(48, 0, {3, 2}) == [
        Candidate(0, -2, "zone"), Candidate(2, 3, "control"), Candidate(3, -1, "control")]
    assert token_candidates(33, None, []) == []
    assert token_candidates(33, None, [1]) == [Candidate(1, 1, "control")]
    assert resolve_token(33, None, []) is None


# ---------------------------------------------------------------- void

def test_two_robots_void_a_token():
    # 48 fully in zone 0 (would be +3 for robot 2 alone) touched by robots 2 and 0: nothing at all.
    tokens = [tok(48, -2.75, 0.0), tok(33, 0.0, 0.75)]
    result = score(tokens, ZONES, [(2, 48), (0, 48)], [])
    assert result.scores == {0: 0, 1: 0, 2: 0, 3: 0}
    assert result.breakdown == [entry(48, None, 0, "void")]
    # Out in the open, three robots on ore 33: void too; 48, now untouched, is back to zone 0's
    # -2 (team 2's gold in team 0's zone).
    result = score(tokens, ZONES, [(1, 33), (3, 33), (0, 33)], [])
    assert result.breakdown == [entry(33, None, 0, "void"), entry(48, 0, -2, "zone")]
    assert result.scores == {0: -2, 1: 0, 2: 0, 3: 0}


def test_one_robot_reported_twice_is_not_two_robots():
    # The same (robot, token) pair twice is still one controller: +3 for team 2's own gold 48.
    result = score([tok(48, 0.0, 0.0)], ZONES, [(2, 48), (2, 48)], [])
    assert result.breakdown == [entry(48, 2, 3, "control")]
    assert result.scores[2] == 3


# ---------------------------------------------------------------- "fully in a zone" geometry

def test_token_straddling_a_zone_edge_scores_no_zone_points():
    # Centre on the inner edge x = -2.5: spans x in [-2.555, -2.445], half outside.
    # Centre on the north end y = 1.0 of zone 0: spans y in [0.945, 1.055].
    tokens = [tok(32, -2.5, 0.0), tok(42, -2.75, 1.0)]
    result = score(tokens, ZONES, [], [])
    assert result.breakdown == [] and result.scores == {0: 0, 1: 0, 2: 0, 3: 0}
    # Straddling but controlled: only the control candidate, +1 to robot 1.
    result = score(tokens, ZONES, [(1, 32)], [])
    assert result.breakdown == [entry(32, 1, 1, "control")]


@pytest.mark.parametrize("x, y, heading", [
    (-2.555, 0.0, 0),    # east face exactly on the inner edge x = -2.5
    (-2.945, 0.0, 0),    # west face exactly on the wall x = -3
    (-2.75, 0.945, 0),   # north face exactly on y = 1
    (-2.75, -0.945, 90), # south face on y = -1, turned 90 deg (cos 90 deg is not exactly 0)
    (-2.945, 0.945, 180),  # in the north-west corner, two faces on the boundary
])
def test_boundary_is_inside(x, y, heading):
    t = tok(40, x, y, heading)
    assert zones_holding([t], ZONES) == [0]
    assert score([t], ZONES, [], []).breakdown == [entry(40, 0, 5, "zone")]


def test_one_millimetre_over_the_edge_is_outside():
    # Centre -2.554: east face at x = -2.499, 1 mm past the edge.
    t = tok(40, -2.554, 0.0)
    assert zones_holding([t], ZONES) == [None]
    assert score([t], ZONES, [], []).breakdown == []


def test_rotated_token_with_a_corner_poking_out():
    # Centre (-2.56, 0), inside zone 0. Unturned its east face is at -2.56 + 0.055 = -2.505: in.
    # Turned 45 deg its east corner is at -2.56 + 0.055 * sqrt(2) = -2.4822 > -2.5: out.
    straight, turned = tok(34, -2.56, 0.0), tok(34, -2.56, 0.0, 45)
    assert zones_holding([straight, turned], ZONES) == [0, None]
    assert score([straight], ZONES, [], []).scores[0] == 5
    assert score([turned], ZONES, [], []).breakdown == []


def test_zones_holding_each_zone():
    # One token in the middle of each zone, one in the arena centre, one straddling zone 2's edge.
    tokens = [tok(32, *zone_centre(z)) for z in range(4)]
    tokens = [TokenState(32 + i, t.corners) for i, t in enumerate(tokens)]
    tokens += [tok(40, 0.0, 0.0), tok(41, 2.5, 0.0)]
    assert zones_holding(tokens, ZONES) == [0, 1, 2, 3, None, None]
    assert zones_holding([], ZONES) == []


# ---------------------------------------------------------------- left zone, breakdown order

def test_left_zone_entries_follow_tokens_in_team_order():
    # Given out of order and with a repeat: each team +1 once, entries by team after the tokens.
    tokens = [tok(53, 0.0, 2.75), tok(33, 2.75, 0.0), tok(47, 0.5, 0.5)]
    result = score(tokens, ZONES, [(1, 47)], [3, 0, 3])
    # 33 ore in zone 2: +5 team 2. 47 team 1's gold touched by robot 1: +3 team 1.
    # 53 team 3's gold in zone 1: -2 team 1. Left zone: team 0 +1, team 3 +1.
    assert result.breakdown == [
        entry(33, 2, 5, "zone"),
        entry(47, 1, 3, "control"),
        entry(53, 1, -2, "zone"),
        entry(None, 0, 1, "left zone"),
        entry(None, 3, 1, "left zone"),
    ]
    assert result.scores == {0: 1, 1: 3 - 2, 2: 5, 3: 1}
    assert list(result.breakdown[0].to_json()) == ["code", "team", "points", "for"]


def test_breakdown_order_does_not_depend_on_input_order():
    tokens = [tok(51, -2.75, 0.5), tok(32, -2.75, -0.5), tok(44, 0, 0)]
    a = score(tokens, ZONES, [(3, 44), (1, 32)], [2, 1])
    b = score(tokens[::-1], ZONES, [(1, 32), (3, 44)], [1, 2])
    assert a == b
    assert [e.code for e in a.breakdown] == [32, 44, 51, None, None]


def test_team_without_robot_still_scores_its_zone():
    # Only robot 2 is in the match (it alone touches and leaves), but ore in zone 3 counts for team 3.
    result = score([tok(39, 0.0, -2.75)], ZONES, [], [2])
    assert result.scores == {0: 0, 1: 0, 2: 1, 3: 5}


def test_bad_inputs_are_refused():
    t = [tok(32, 0, 0)]
    with pytest.raises(ValueError):
        score(t, ZONES, [(4, 32)], [])      # no robot zone 4
    with pytest.raises(ValueError):
        score(t, ZONES, [(1, 33)], [])      # 33 is not among the tokens
    with pytest.raises(ValueError):
        score(t, ZONES, [], [-1])
    with pytest.raises(ValueError):
        score(t + t, ZONES, [], [])         # duplicate code
    with pytest.raises(ValueError):
        score(t, ZONES[:3], [], [])
    with pytest.raises(ValueError):
        zones_holding(t, [(1.0, 0.0, 0.0, 1.0)] * 4)  # x_min > x_max


# ---------------------------------------------------------------- outside_zone

def test_robot_inside_its_zone_is_not_outside():
    # Start pose of zone 0: centre 0.25 m from the wall, facing east: x in [-2.95, -2.55].
    assert not outside_zone(robot(0, -2.75, 0.0).corners, ZONES[0])
    # Turned 90 deg: x in [-2.9, -2.6], y in [-0.2, 0.2].
    assert not outside_zone(robot(0, -2.75, 0.0, 90).corners, ZONES[0])


def test_robot_straddling_the_edge_is_not_outside():
    # Centre on the edge x = -2.5: x in [-2.7, -2.3].
    assert not outside_zone(robot(0, -2.5, 0.0).corners, ZONES[0])
    # Off the north end: y in [0.9, 1.3] when facing north at y = 1.1.
    assert not outside_zone(robot(0, -2.75, 1.1, 90).corners, ZONES[0])


def test_robot_touching_the_edge_is_not_outside_and_just_past_it_is():
    # Centre -2.3 facing east: back face at -2.3 - 0.2 = -2.5, exactly on the edge.
    assert not outside_zone(robot(0, -2.3, 0.0).corners, ZONES[0])
    # Centre -2.299: back face at -2.499, 1 mm clear.
    assert outside_zone(robot(0, -2.299, 0.0).corners, ZONES[0])
    # North of zone 0, facing north at y = 1.2: back face at y = 1.0, on the edge; 1.201: clear.
    assert not outside_zone(robot(0, -2.75, 1.2, 90).corners, ZONES[0])
    assert outside_zone(robot(0, -2.75, 1.201, 90).corners, ZONES[0])


def test_rotated_robot_near_a_zone_corner():
    # Zone 0's north-east corner is (-2.5, 1). A robot turned 45 deg has its back face 0.2 m from
    # its centre along the diagonal (-1, -1)/sqrt2, and its bounding box reaches
    # (0.2 + 0.15)/sqrt2 = 0.2475 m from the centre in x and y.
    # Centre 0.25 m along the diagonal from the corner: the back face is 0.05 m clear of the corner,
    # yet the bounding box still overlaps the zone (0.25/sqrt2 = 0.177 < 0.2475), and neither back
    # corner is in the zone: (-2.5707, 1.1414) is north of it, (-2.3939, 0.9293) east of it.
    d = 0.25 / math.sqrt(2)
    clear = robot(0, -2.5 + d, 1.0 + d, 45).corners
    assert outside_zone(clear, ZONES[0])
    assert outside_zone(clear[::-1], ZONES[0])  # corner order (direction) does not matter
    # At 0.15 m the back face crosses the corner by 0.05 m: overlapping.
    d = 0.15 / math.sqrt(2)
    assert not outside_zone(robot(0, -2.5 + d, 1.0 + d, 45).corners, ZONES[0])
    # At exactly 0.2 m the back face touches the corner point: not outside.
    d = 0.2 / math.sqrt(2)
    assert not outside_zone(robot(0, -2.5 + d, 1.0 + d, 45).corners, ZONES[0])


def test_robot_far_away_and_teams_outside():
    robots = [
        robot(0, -2.75, 0.0),          # in zone 0
        robot(1, 0.0, 0.0, -90),       # arena centre, far from zone 1
        robot(2, 2.75, 0.5, 180),      # in zone 2 (y in [0.35, 0.65])
        robot(3, 2.75, 0.0, 90),       # in zone 2, not its own zone 3
    ]
    assert outside_zone(robots[1].corners, ZONES[1])
    assert teams_outside(robots, ZONES) == [1, 3]
    assert teams_outside([], ZONES) == []


def _clip_area(poly, rect):
    """Area of poly (convex, list of (x, y)) clipped to rect, by Sutherland-Hodgman."""
    x_min, y_min, x_max, y_max = rect
    edges = [lambda p: p[0] - x_min, lambda p: x_max - p[0],
             lambda p: p[1] - y_min, lambda p: y_max - p[1]]
    pts = list(poly)
    for inside in edges:
        out = []
        for i, p in enumerate(pts):
            q = pts[(i + 1) % len(pts)]
            fp, fq = inside(p), inside(q)
            if fp >= 0:
                out.append(p)
            if (fp >= 0) != (fq >= 0):
                t = fp / (fp - fq)
                out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
        pts = out
        if not pts:
            return 0.0
    return abs(sum(pts[i][0] * pts[i - 1][1] - pts[i - 1][0] * pts[i][1] for i in range(len(pts)))) / 2


def _point_segment(p, a, b):
    ax, ay = b[0] - a[0], b[1] - a[1]
    t = max(0.0, min(1.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / (ax * ax + ay * ay)))
    return math.hypot(p[0] - a[0] - t * ax, p[1] - a[1] - t * ay)


def _gap(poly, rect):
    """Distance between convex poly and rect: 0 if they overlap with positive area."""
    if _clip_area(poly, rect) > 1e-12:
        return 0.0
    x_min, y_min, x_max, y_max = rect
    r = [(x_min, y_min), (x_max, y_min), (x_max, y_max), (x_min, y_max)]
    best = math.inf
    for a_poly, b_poly in ((poly, r), (r, poly)):
        for p in a_poly:
            for i in range(4):
                best = min(best, _point_segment(p, b_poly[i], b_poly[(i + 1) % 4]))
    return best


@settings(max_examples=400, deadline=None)
@given(
    x=st.floats(-3.2, -2.3), y=st.floats(-1.3, 1.3), heading=st.floats(-180, 180),
    length=st.floats(0.05, 0.6), width=st.floats(0.05, 0.6),
)
def test_outside_zone_agrees_with_polygon_distance(x, y, heading, length, width):
    corners = box(x, y, length, width, heading)
    gap = _gap([tuple(p) for p in corners.tolist()], ZONES[0])
    if gap > 1e-6:
        assert outside_zone(corners, ZONES[0])
    elif gap == 0.0:
        assert not outside_zone(corners, ZONES[0])


# -- why the score changed between two samples -------------------------------------------------

def test_changes_from_nothing_name_each_token_and_why():
    # Ore 32 fully in zone 0 (+5 team 0); gold 45 touched by robot 1 (+3 team 1); ore 33 untouched
    # in the open (nothing: no change); team 2's robot has left its zone (+1).
    now = score([tok(32, -2.75, 0.0), tok(45, 0.0, 0.0), tok(33, 1.0, 1.0)], ZONES, [(1, 45)], [2])
    got = changes(250_000_000, NOTHING_SCORED, now)
    assert got == [
        ScoreChange(250_000_000, 32, None, entry(32, 0, 5, "zone"), ("entered zone",), zone=0),
        ScoreChange(250_000_000, 45, None, entry(45, 1, 3, "control"), ("control gained",), by=(1,)),
        ScoreChange(250_000_000, None, None, entry(None, 2, 1, "left zone"), ("left-zone point",)),
    ]
    assert [c.deltas() for c in got] == [{0: 5}, {1: 3}, {2: 1}]
    # The same moment again: nothing changed, and a left-zone point is new only once.
    assert changes(500_000_000, now, now) == []


def test_a_token_pushed_into_a_zone_and_let_go():
    # Robot 0 pushes ore 32 (+1 team 0), then it is fully in zone 0 and still touched (+5: zone
    # beats control), then the robot backs off (still +5: no change).
    pushed = score([tok(32, -2.3, 0.0)], ZONES, [(0, 32)], [])
    home = score([tok(32, -2.75, 0.0)], ZONES, [(0, 32)], [])
    left = score([tok(32, -2.75, 0.0)], ZONES, [], [])
    assert changes(1, pushed, home) == [
        ScoreChange(1, 32, entry(32, 0, 1, "control"), entry(32, 0, 5, "zone"), ("entered zone",), zone=0,
                    by=(0,), was_by=(0,))]
    assert changes(1, pushed, home)[0].deltas() == {0: 4}
    assert changes(2, home, left) == []


def test_fools_gold_taken_out_of_a_zone_by_its_owner():
    # Team 2's gold 48 in zone 0 (-2 team 0); robot 2 pulls it out: +3 team 2, and team 0 gets its
    # 2 back. One change gives points to both teams.
    before = score([tok(48, -2.75, 0.0)], ZONES, [], [])
    after = score([tok(48, -2.3, 0.0)], ZONES, [(2, 48)], [])
    [change] = changes(5, before, after)
    assert change == ScoreChange(5, 48, entry(48, 0, -2, "zone"), entry(48, 2, 3, "control"),
                                 ("left zone", "control gained"), was_zone=0, by=(2,))
    assert change.deltas() == {0: 2, 2: 3}


def test_a_second_robot_voids_a_token_and_leaving_it_gives_it_back():
    one = score([tok(36, 0.0, 0.0)], ZONES, [(1, 36)], [])
    two = score([tok(36, 0.0, 0.0)], ZONES, [(1, 36), (3, 36)], [])
    back = score([tok(36, 0.0, 0.0)], ZONES, [(3, 36)], [])
    [void] = changes(1, one, two)
    assert void == ScoreChange(1, 36, entry(36, 1, 1, "control"), entry(36, None, 0, "void"),
                               ("control gained", "voided"), by=(1, 3), was_by=(1,))
    assert void.deltas() == {1: -1}
    [regained] = changes(2, two, back)
    assert regained == ScoreChange(2, 36, entry(36, None, 0, "void"), entry(36, 3, 1, "control"),
                                   ("control lost",), by=(3,), was_by=(1, 3))
    assert regained.deltas() == {3: 1}


def test_the_changes_add_up_to_the_score_differences():
    """Over a run of samples, every team's score moves by exactly what the changes say."""
    frames = [
        ([tok(32, 0.0, 0.0), tok(42, 1.0, 0.0)], [], []),
        ([tok(32, -2.3, 0.0), tok(42, 1.0, 0.0)], [(0, 32)], []),
        ([tok(32, -2.75, 0.0), tok(42, 1.0, 0.0)], [(0, 32), (1, 42)], [0]),
        ([tok(32, -2.75, 0.0), tok(42, 2.75, 0.0)], [(1, 42), (2, 42)], [0, 1]),
        ([tok(32, -2.75, 0.0), tok(42, 2.75, 0.0)], [], [0, 1]),
    ]
    last = NOTHING_SCORED
    for t, (tokens, touching, left) in enumerate(frames):
        now = score(tokens, ZONES, touching, left)
        moved = {team: now.scores[team] - last.scores[team] for team in range(4)}
        said = {team: 0 for team in range(4)}
        for change in changes(t, last, now):
            for team, d in change.deltas().items():
                said[team] += d
        assert said == moved, t
        last = now
    # The last frame: 32 in zone 0 (+5), 42 (team 0's gold) in zone 2 (-2 team 2), both left-zone points.
    assert last.scores == {0: 6, 1: 1, 2: -2, 3: 0}
