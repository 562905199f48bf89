"""Prospector: a Gold Rush robot that pushes ore and its own team's gold into its zone.

The plan, over and over until the match ends:

1. Look (R.see) and work out from the wall markers where we are, and where every token in the
   picture is. We keep a map of all the tokens we have seen, because the camera only sees
   about 70 degrees of the arena at a time.
2. Pick the token most worth fetching: ore scores 5 in our zone, our own gold 7; a near token
   beats a far one. Tokens already in a zone are left alone. Fool's gold (another team's gold)
   costs us 2 if it ends up in our zone, so we never push it and plan our pushes around it.
3. Plan the token's way home: straight into our zone, or through a "gate" in front of the zone
   when a straight push would hit fool's gold (three pieces start right in front of our zone).
4. Drive round to a spot just behind the token, turn to face home, check that the token is
   still there, then push it home in short curves, stopping between them to look and steer.
5. Back out of the zone, check that the token is in, turn round and start again. When we
   know of nothing worth fetching, we drive out a little way and look all round.

The robot has no gripper: it pushes tokens with its flat front face. It has no wheel encoders
either: it drives by time and checks with the camera where it ended up (see motion.py).
Positions are metres from the arena's centre, headings degrees anticlockwise from east
(see arena_map.py).
"""

import math
import time

import robot

import arena_map
import position
from motion import Wheels

# Camera resolutions: bigger pictures see further, but take longer (0.64 s per 640 pixels of width).
QUICK = (640, 480)     # 0.64 s: wall markers up to about 2.3 m away, tokens up to 0.9 m
SHARP = (1296, 976)    # 1.30 s: wall markers up to about 5 m, tokens up to 2 m
WIDE = (1920, 1440)    # 1.92 s: wall markers up to about 7 m, tokens up to 2.9 m
TOKEN_RANGE = {QUICK: 0.8, SHARP: 1.8, WIDE: 2.6}   # where we are sure to see a token in view

FRONT = 0.20                     # the robot's centre to its front face
CONTACT = FRONT + 0.055          # the robot's centre to the centre of a token touching its front
LINE_UP = 0.50                   # the robot's centre to the token's when we line up behind it:
                                 # the camera still sees the marker on its top from there
AVOID = 0.30                     # drive with our centre at least this far from any token's centre
CLEARANCE = 0.36                 # and push tokens at least this far past fool's gold
HOME_DEPTH = 0.20                # push tokens until their centre is this far from our wall
GATE_DEPTHS = (1.9, 2.5)         # gates in front of our zone, past the fool's gold that starts there
# Where along our wall to deliver (metres, left positive), in order of preference.
LANES = (0.375, -0.375, 0.0, 0.65, -0.65, 0.2, -0.2, 0.5, -0.5)
VANTAGE_POINTS = ((2.2, 1.0), (2.2, -1.0), (3.0, 0.0))   # (depth, along) to look round from
PUSH_STEP = 0.7                  # metres pushed between two looks
LOOK_AHEAD = 0.5                 # steer for the point of the route this far ahead of the token
MAX_CURVE = 1.2                  # sharpest curve (1 / radius) that keeps a token on the front face
CORNER = 45                      # degrees: a sharper turn than this, and we line up again instead
VALUE = {"ore": 5, "gold": 7}    # points for a token in our zone; fool's gold is not in here

R = robot.Robot()
ZONE = R.zone
wheels = Wheels(R)
tokens = {}     # code -> position.Sighting: every token we have seen, where we last saw it
failures = {}   # code -> how many times fetching that token went wrong


# -- geometry -------------------------------------------------------------------------------------

def distance(ax, ay, bx, by):
    return math.hypot(bx - ax, by - ay)


def heading_to(ax, ay, bx, by):
    """The heading (degrees) from point a to point b."""
    return math.degrees(math.atan2(by - ay, bx - ax))


def gap_to_segment(px, py, ax, ay, bx, by):
    """How far the point p is from the line segment a-b, and how far along it (0 at a, 1 at b)
    the nearest point lies."""
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / length2))
    return distance(px, py, ax + t * dx, ay + t * dy), t


def path_length(x, y, points):
    total = 0.0
    for px, py in points:
        total += distance(x, y, px, py)
        x, y = px, py
    return total


def in_front(pose, metres):
    """The point `metres` ahead of the robot's centre."""
    dx, dy = arena_map.direction(pose.heading)
    return pose.x + metres * dx, pose.y + metres * dy


def after_arc(pose, metres, curvature):
    """Where a robot at `pose` should end up after driving `metres` along a circle of
    curvature `curvature` (as motion.Wheels.arc does), if nothing gets in the way."""
    turn = metres * curvature          # radians
    a = math.radians(pose.heading)
    if abs(turn) < 1e-6:
        return position.Pose(pose.x + metres * math.cos(a), pose.y + metres * math.sin(a), pose.heading)
    x = pose.x + (math.sin(a + turn) - math.sin(a)) / curvature
    y = pose.y - (math.cos(a + turn) - math.cos(a)) / curvature
    return position.Pose(x, y, position.wrap(pose.heading + math.degrees(turn)))


# -- looking --------------------------------------------------------------------------------------

def look(res=SHARP, guess=None):
    """Take a picture and update the token map. Returns our pose and a dict of the tokens in
    the picture. If the picture does not tell us well enough where we are (see
    position.robot_pose), we take a wide one as well and work from both (we are standing
    still); failing that the pose is `guess` (where we think we are, if we know), or None."""
    markers = R.see(res=res)
    pose = position.robot_pose(markers)
    if pose is None and res != WIDE:
        markers += R.see(res=WIDE)
        res = WIDE
        pose = position.robot_pose(markers)
    pose = pose or guess
    if pose is None:
        return None, {}
    seen = position.token_sightings(markers, pose, time.time())
    forget_missing(pose, seen, res)
    tokens.update(seen)
    return pose, seen


def forget_missing(pose, seen, res):
    """Drop the tokens of our map that should be in this picture but are not: they have moved."""
    cam_x, cam_y = position.camera_position(pose)
    for code, s in list(tokens.items()):
        if code in seen:
            continue
        bearing = position.wrap(heading_to(cam_x, cam_y, s.x, s.y) - pose.heading)
        if abs(bearing) < 28 and 0.5 < distance(cam_x, cam_y, s.x, s.y) < TOKEN_RANGE[res]:
            del tokens[code]


def find_myself(res=SHARP, may_move=True):
    """Look until we know where we are and return our pose. If we do not (look() tries a wider
    picture too), then, if allowed (not while pushing a token), turn a little or back off
    (another robot may be right in front of us) and try again. Returns None if not allowed to
    move."""
    attempt = 0
    while True:
        pose, _ = look(res)
        if pose is not None or not may_move:
            return pose
        if attempt % 2 == 0:
            wheels.turn(45)
        else:
            wheels.forward(-0.2)
        attempt += 1


def resolution_for(pose):
    """A quick picture is enough near our own wall (which we face while pushing); elsewhere
    we need a sharper one to see a wall far enough away."""
    depth, _ = arena_map.zone_coords(ZONE, *position.camera_position(pose))
    return QUICK if depth < 2.0 else SHARP


# -- planning -------------------------------------------------------------------------------------

def fools_gold():
    """Where the fool's gold we know of is: a list of (x, y)."""
    return [(s.x, s.y) for s in tokens.values() if s.kind == "fools-gold"]


def route_is_clear(x, y, route, fools):
    """True if a token pushed from (x, y) through the points of `route` (and the robot lined up
    behind it) stays CLEARANCE away from all the fool's gold at the points in `fools`."""
    hx, hy = route[0]
    back = LINE_UP / max(distance(x, y, hx, hy), 1e-6)
    start = (x - (hx - x) * back, y - (hy - y) * back)    # where the robot lines up
    points = [start, (x, y)] + list(route)
    for fx, fy in fools:
        for (ax, ay), (bx, by) in zip(points, points[1:]):
            if gap_to_segment(fx, fy, ax, ay, bx, by)[0] < CLEARANCE:
                return False
    return True


def lane_is_taken(goal, x, y):
    """True if a token we delivered before sits at `goal` (not counting the one at (x, y),
    which is the one we want to push there)."""
    for s in tokens.values():
        if distance(s.x, s.y, *goal) < 0.2 and distance(s.x, s.y, x, y) > 0.1:
            return True
    return False


def possible_routes(x, y):
    """Every way we consider pushing a token at (x, y) home, as (length, route) pairs, shortest
    first. A route is a list of points ending in our zone: straight in, or through a gate."""
    depth, _ = arena_map.zone_coords(ZONE, x, y)
    routes = []
    for preference, lane in enumerate(LANES):
        goal = arena_map.zone_point(ZONE, HOME_DEPTH, lane)
        # A free lane is better, but a token can also go in front of one delivered before.
        extra = 1.0 if lane_is_taken(goal, x, y) else 0.0
        # Between two ways of the same length we take the lane that comes first in LANES: our
        # left one. As all four robots run this program, that keeps them out of each other's
        # way when they fetch the ore around the middle.
        extra += 0.02 * preference
        routes.append((distance(x, y, *goal) + extra, [goal]))
        for gate_depth in GATE_DEPTHS:
            if depth > gate_depth + 0.2:
                route = [arena_map.zone_point(ZONE, gate_depth, lane), goal]
                routes.append((path_length(x, y, route) + 0.3 + extra, route))   # a corner costs time
    routes.sort(key=lambda pair: pair[0])
    return routes


def route_home(x, y):
    """The points a token at (x, y) should be pushed through to reach our zone: the shortest
    way that keeps clear of fool's gold, or None if every way is blocked."""
    fools = fools_gold()
    for _, route in possible_routes(x, y):
        if route_is_clear(x, y, route, fools):
            return route
    return None


def line_up_point(x, y, route):
    """Where the robot's centre goes to push a token at (x, y) towards the first route point."""
    hx, hy = route[0]
    dx, dy = arena_map.direction(heading_to(x, y, hx, hy))
    return x - LINE_UP * dx, y - LINE_UP * dy


def worth_fetching(s):
    """True if the token seen as `s` could score for us and is not already scoring for anyone."""
    if s.kind not in VALUE or failures.get(s.code, 0) >= 2:
        return False
    if arena_map.token_in_zone(ZONE, s.x, s.y):
        return False
    return arena_map.in_any_zone(s.x, s.y) in (None, ZONE)


def score(s, metres):
    """How much fetching the token seen as `s` is worth if it takes `metres` of driving."""
    points_per_metre = VALUE[s.kind] / (metres + 2.0)   # the 2 stands for the time spent looking
    if time.time() - s.time > 30:
        points_per_metre *= 0.7     # seen a while ago: someone may have moved it since
    # All four robots run this program. Preferring tokens to our left (a little) sends them
    # different ways at the start, instead of all into the middle at once.
    _, along = arena_map.zone_coords(ZONE, s.x, s.y)
    return points_per_metre * (1 + 0.05 * along)


def choose_target(pose):
    """The token most worth fetching now, or None.

    Planning a route takes a while, so we first rate every token as if the way there and home
    were straight lines (it can only be longer), and plan routes best first, until the next
    token could not beat the best one found even with straight lines."""
    hopefuls = []
    for s in tokens.values():
        if worth_fetching(s):
            depth, _ = arena_map.zone_coords(ZONE, s.x, s.y)
            there = max(0.0, distance(pose.x, pose.y, s.x, s.y) - LINE_UP)
            home = max(0.0, depth - HOME_DEPTH)
            hopefuls.append((score(s, there + home), s))
    hopefuls.sort(key=lambda pair: -pair[0])
    best, best_score = None, 0.0
    for hope, s in hopefuls:
        if hope <= best_score:
            break
        route = route_home(s.x, s.y)
        if route is None:
            continue
        lx, ly = line_up_point(s.x, s.y, route)
        if not arena_map.inside_arena(lx, ly, margin=0.3):
            continue      # too near a wall to get behind it
        value = score(s, distance(pose.x, pose.y, lx, ly) + path_length(s.x, s.y, route))
        if value > best_score:
            best, best_score = s, value
    return best


# -- driving --------------------------------------------------------------------------------------

def next_waypoint(pose, x, y, avoid):
    """Where to drive next on the way to (x, y): straight there, or, if a token is in the way,
    to a point beside it. A token we are already level with is not in the way: we are passing
    it (and stepping aside for it again would only take us back and forth)."""
    first, first_t = None, 2.0
    length = distance(pose.x, pose.y, x, y)
    for ox, oy in avoid:
        gap, t = gap_to_segment(ox, oy, pose.x, pose.y, x, y)
        ahead = t * length > AVOID / 2
        if gap < AVOID and ahead and t < 1 and t < first_t and distance(ox, oy, x, y) > AVOID:
            first, first_t = (ox, oy), t
    if first is None:
        return x, y
    ox, oy = first
    # Pass the token on the side the straight line already passes it.
    dx, dy = arena_map.direction(heading_to(pose.x, pose.y, x, y))
    left_of_line = dx * (oy - pose.y) - dy * (ox - pose.x) > 0
    side = -1 if left_of_line else 1
    return ox - side * dy * 1.5 * AVOID, oy + side * dx * 1.5 * AVOID


def drive_to(pose, x, y, avoid=(), watch=None):
    """Drive the robot's centre to (x, y), going round the tokens at the points in `avoid`.
    Returns where we ended up: give up after a few tries (another robot may be in the way),
    or as soon as the token with code `watch` drops out of our map (someone has moved it)."""
    for _ in range(5):
        if watch is not None and watch not in tokens:
            break
        wx, wy = next_waypoint(pose, x, y, avoid)
        metres = distance(pose.x, pose.y, wx, wy)
        if (wx, wy) == (x, y) and metres < 0.06:
            break
        bearing = position.wrap(heading_to(pose.x, pose.y, wx, wy) - pose.heading)
        wheels.turn(bearing)
        wheels.forward(metres)
        new = find_myself()
        if distance(pose.x, pose.y, new.x, new.y) > 0.8 * metres:
            # Not blocked: any heading error came from the turn, so learn from it.
            wheels.learn_turn(bearing, position.wrap(new.heading - pose.heading))
        else:
            wheels.forward(-0.15)       # bumped into something: back off and try again
            new = find_myself()
        pose = new
    return pose


def turn_to(pose, heading):
    """Turn on the spot to face `heading`, checking with the camera. Another robot may stop
    the turn: then we try turning the other way round. Returns our pose and what we saw."""
    seen = {}
    for attempt in range(3):
        error = position.wrap(heading - pose.heading)
        if abs(error) < 5 and attempt > 0:
            break
        if attempt == 2:
            error -= math.copysign(360, error)      # the long way round
        wheels.turn(error)
        new, seen = look(resolution_for(pose), guess=position.Pose(pose.x, pose.y, heading))
        wheels.learn_turn(error, position.wrap(new.heading - pose.heading))
        pose = new
    return pose, seen


def calibrate(start):
    """Drive straight out of our zone and see how far we really went and how much we turned:
    that tells us how different our two motors are (see motion.Wheels)."""
    wheels.forward(0.6)
    after = find_myself(WIDE)
    wheels.learn_drift(position.wrap(after.heading - start.heading), 0.6)
    wheels.learn_speed(0.6, distance(start.x, start.y, after.x, after.y))
    print(f"motors: trim {wheels.trim:+.3f}, {wheels.speed:.3f} m/s at full power")
    return after


# -- fetching a token -----------------------------------------------------------------------------

def push_home(pose, route):
    """Push the token on our front face along `route` into our zone, steering between short
    pushes. Returns our pose and how it went: "home", "corner" (the route turns too sharply to
    push round: we must line up again) or "stuck" (something is in the way)."""
    start = in_front(pose, CONTACT)                 # where the token starts out
    stuck = 0
    checked = None                                  # the fool's gold we last checked the route against
    while stuck < 2:
        tx, ty = in_front(pose, CONTACT)            # where the token should be now
        fools = fools_gold()
        # Plan again only when we have seen more of the fool's gold (after a look): planning
        # again straight after rounding a gate would only send us back to the gate.
        if fools != checked:
            checked = fools
            if not route_is_clear(tx, ty, route, fools):
                route = route_home(tx, ty) or route
                start = (tx, ty)
        togo = distance(tx, ty, *route[0])
        if len(route) > 1 and togo < turn_early(start, route):
            start, route = route[0], route[1:]      # round the gate: on to the next point
            continue
        # Steer for a point a little further along the route (not for the end of the line, or
        # we would cut corners wide), on the circle through it: the token in front follows.
        ax, ay = point_ahead(start, route[0], tx, ty, LOOK_AHEAD)
        bearing = math.radians(position.wrap(heading_to(pose.x, pose.y, ax, ay) - pose.heading))
        if abs(bearing) > math.radians(CORNER):
            return pose, "corner"
        curve = 2 * math.sin(bearing) / max(distance(pose.x, pose.y, ax, ay), 0.1)
        curve = max(-MAX_CURVE, min(MAX_CURVE, curve))
        step = min(PUSH_STEP, togo)
        wheels.arc(step, curve)
        if len(route) == 1 and step == togo:
            # Home. Our wall is too close to see now, so work out where we are.
            return after_arc(pose, step, curve), "home"
        new = find_myself(resolution_for(pose), may_move=False)
        if new is None:
            # The tokens already home can hide our wall's markers: carry on by dead reckoning.
            new = after_arc(pose, step, curve)
        elif distance(pose.x, pose.y, new.x, new.y) < 0.4 * step:
            stuck += 1                              # something is in the way
        pose = new
    return pose, "stuck"


def turn_early(start, route):
    """How far before a gate to start turning onto the next part of the route, so that the
    sharpest curve we push round just touches both parts (and cuts the corner only a little)."""
    before = heading_to(*start, *route[0])
    after = heading_to(*route[0], *route[1])
    corner = math.radians(abs(position.wrap(after - before)))
    return min(0.6, math.tan(corner / 2) / MAX_CURVE) + 0.05


def point_ahead(a, b, x, y, ahead):
    """The point `ahead` metres further along the line from a to b than the point of it
    nearest to (x, y), but not past b."""
    length = distance(*a, *b)
    if length < 1e-6:
        return b
    _, t = gap_to_segment(x, y, *a, *b)
    t = min(1.0, t + ahead / length)
    return a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])


def line_up(pose, target, route):
    """Drive round behind `target` to push it along `route`, face it and check that it is
    still there. Returns our pose and where the token really is (None if it is gone)."""
    lx, ly = line_up_point(target.x, target.y, route)
    pose = drive_to(pose, lx, ly, [(s.x, s.y) for s in tokens.values()], watch=target.code)
    if target.code not in tokens:
        print(f"  {target.code} is not there any more")
        return pose, None
    if distance(pose.x, pose.y, lx, ly) > 0.1:
        give_up_on(target.code, "could not get behind it")
        return pose, None
    pose, seen = turn_to(pose, heading_to(target.x, target.y, *route[0]))
    if target.code not in seen:
        print(f"  {target.code} is not there any more")
        tokens.pop(target.code, None)      # forget it until we see it again
        return pose, None
    # Face it exactly: the picture shows where it really is.
    target = seen[target.code]
    facing = heading_to(pose.x, pose.y, target.x, target.y)
    wheels.turn(position.wrap(facing - pose.heading))
    return position.Pose(pose.x, pose.y, facing), target


def give_up_on(code, why):
    """Say why fetching token `code` failed; after two failures we leave it alone."""
    print(f"  giving up on {code}: {why}")
    failures[code] = failures.get(code, 0) + 1


def fetch(pose, target):
    """Fetch one token: line up behind it, push it home, back off and check that it is in.
    Returns our pose."""
    code = target.code
    print(f"fetching {target.kind} {code} from ({target.x:.2f}, {target.y:.2f})")
    for _ in range(3):
        route = route_home(target.x, target.y)
        if route is None:
            give_up_on(code, "fool's gold in the way")
            return pose
        print("  pushing it via", ", ".join(f"({x:.2f}, {y:.2f})" for x, y in route))
        pose, target = line_up(pose, target, route)
        if target is None:
            return pose
        pose, outcome = push_home(pose, route_home(target.x, target.y) or route)
        if outcome != "corner":
            break
        # Too sharp a corner to push round: back off and line up again for the new direction.
        x, y = in_front(pose, CONTACT)
        target = position.Sighting(code, target.kind, x, y, time.time())
        wheels.forward(-0.3)
        pose = find_myself()
    # Back out, far enough for the camera to see the token, and check.
    wheels.forward(-0.45)
    pose, seen = look(QUICK, guess=after_arc(pose, -0.45, 0.0))
    if outcome == "home" and code in seen and arena_map.token_in_zone(ZONE, seen[code].x, seen[code].y):
        print(f"  {code} is home")
    else:
        give_up_on(code, "it did not get home")
    return pose


def survey(pose):
    """Turn to face the middle of the arena and take a wide picture of it."""
    wheels.turn(position.wrap(heading_to(pose.x, pose.y, 0.0, 0.0) - pose.heading))
    return find_myself(WIDE)


def explore(pose, vantage):
    """Nothing we know of is worth fetching: drive out to `vantage` (depth, along in our zone's
    terms) and look all round from there."""
    x, y = arena_map.zone_point(ZONE, *vantage)
    print(f"exploring from ({x:.2f}, {y:.2f})")
    pose = drive_to(pose, x, y, [(s.x, s.y) for s in tokens.values()])
    for _ in range(4):
        wheels.turn(90)
        pose = find_myself(WIDE)
    return pose


def look_both_ways():
    """Look left and right as well as ahead: there is fool's gold on both sides in front of our
    zone, and we must know where it is before we push anything past it."""
    wheels.turn(60)
    find_myself(WIDE)
    wheels.turn(-120)
    find_myself(WIDE)
    wheels.turn(60)
    return find_myself(WIDE)


def main():
    print(f"prospector in zone {ZONE}")
    pose = find_myself(WIDE)
    calibrate(pose)
    pose = look_both_ways()
    explorations = 0
    while True:
        target = choose_target(pose)
        if target is None:
            pose = explore(pose, VANTAGE_POINTS[explorations % len(VANTAGE_POINTS)])
            explorations += 1
            continue
        pose = fetch(pose, target)
        pose = survey(pose)


main()
