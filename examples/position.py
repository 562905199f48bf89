"""Working out where the robot and the tokens are from what R.see() returns.

We know where every arena marker is on the wall (arena_map.wall_marker). The camera tells us
how far away each marker is (marker.dist) and in which direction (marker.rot_y, very precise).
Two or more arena markers in one picture place the robot: we fit the pattern of where we see
them onto where they are. One alone also does, using how much it is turned away from us
(marker.orientation.rot_y), but that angle wobbles by several degrees from picture to picture.
Once we know where the robot is, each token marker gives the token's position in the arena too.

The 2019 robot's distances are off: its library told the camera software that every marker is
0.1 m wide (its black square), whatever its real size, so marker.dist reads 1.2 times the true
distance for a token and 0.48 times for a wall marker. marker.info.size is the real size, so
true_distance() scales dist back. (In robocon, `assumed_marker_width = "true"` in the robot's
[camera] config gives true distances; then use marker.dist as it is.)

Headings are degrees anticlockwise from east (see arena_map). The camera reports angles the
other way round (rot_y is positive to the RIGHT), so watch the signs below.
"""

import math
from collections import namedtuple

import arena_map

CAMERA_FORWARD = 0.20   # the camera sits on the front face, 20 cm ahead of the robot's centre
LIBRARY_MARKER_WIDTH = 0.1   # what the 2019 library told the camera software every marker measures

Pose = namedtuple("Pose", "x y heading")                 # the robot's centre, metres and degrees
Sighting = namedtuple("Sighting", "code kind x y time")  # a token's centre when we last saw it


def wrap(angle):
    """An angle in degrees brought into -180..180."""
    return (angle + 180.0) % 360.0 - 180.0


def true_distance(marker):
    """The real distance to the marker: the robot's marker.dist, scaled by how much bigger the
    marker really is than the 0.1 m the library assumed."""
    return marker.dist * marker.info.size / LIBRARY_MARKER_WIDTH


def flat_distance(marker):
    """True distance to the marker measured along the floor (dist is the straight line, which
    also climbs or drops between the camera's height and the marker's)."""
    return true_distance(marker) * math.cos(math.radians(marker.centre.polar.rot_x))


def facing_heading(marker, robot_heading):
    """The heading the marker's face points along, in arena terms.

    orientation.rot_y is 0 when the face looks straight back at the camera and grows as it turns
    clockwise seen from above, so the face points along robot_heading + 180 - rot_y.
    """
    return wrap(robot_heading + 180.0 - marker.orientation.rot_y)


def marker_position(marker, pose):
    """Arena (x, y) of a marker's centre seen from the robot at `pose`."""
    cam_x, cam_y = camera_position(pose)
    dx, dy = arena_map.direction(pose.heading - marker.rot_y)
    d = flat_distance(marker)
    return cam_x + d * dx, cam_y + d * dy


def camera_position(pose):
    """Arena (x, y) of the camera of the robot at `pose`."""
    dx, dy = arena_map.direction(pose.heading)
    return pose.x + CAMERA_FORWARD * dx, pose.y + CAMERA_FORWARD * dy


def apparent_size(marker):
    """How big the marker looks in the picture: its shortest side, in pixels. Its distance is
    only as good as that: a small marker's dist can be several percent out, a big one's is not."""
    corners = [(v.image.x, v.image.y) for v in marker.vertices]
    return min(math.hypot(bx - ax, by - ay) for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1]))


# How far off we expect the camera's numbers to be: the direction to a marker (rot_y) is good to
# a twentieth of a degree; its distance to 2 % at 60 pixels, better for bigger markers.
BEARING_ERROR = math.radians(0.05)


def distance_error(marker):
    return 0.02 * (60.0 / apparent_size(marker)) ** 2 * flat_distance(marker)


class WallSighting(namedtuple("WallSighting", "x y bearing distance error")):
    """An arena marker as seen: where it is in the arena (x, y), which way it is from the camera
    (bearing, radians, left positive) and how far (distance, metres along the floor, +- error)."""


def wall_sightings(markers):
    out = []
    for m in markers:
        if m.info.marker_type == "arena":
            (x, y), _ = arena_map.wall_marker(m.info.code)
            out.append(WallSighting(x, y, math.radians(-m.rot_y), flat_distance(m), distance_error(m)))
    return out


def camera_from_one(marker):
    """(x, y, heading in radians) of the camera from one arena marker: its orientation gives our
    heading (to a few degrees only), and we step back from it along the line of sight."""
    (x, y), facing = arena_map.wall_marker(marker.info.code)
    heading = math.radians(facing + 180.0 + marker.orientation.rot_y)
    direction = heading - math.radians(marker.rot_y)
    d = flat_distance(marker)
    return x - d * math.cos(direction), y - d * math.sin(direction), heading


def camera_from_pattern(seen):
    """(x, y, heading) of the camera from two or more sightings: turn and shift the pattern of
    where we see them (in our own frame: x forward, y left) until it lies best over where they
    are (least squares, bigger-looking markers counting more)."""
    points = [(s.distance * math.cos(s.bearing), s.distance * math.sin(s.bearing)) for s in seen]
    weights = [1.0 / (s.error * s.error) for s in seen]
    total = sum(weights)
    px = sum(w * p[0] for w, p in zip(weights, points)) / total
    py = sum(w * p[1] for w, p in zip(weights, points)) / total
    wx = sum(w * s.x for w, s in zip(weights, seen)) / total
    wy = sum(w * s.y for w, s in zip(weights, seen)) / total
    dot = cross = 0.0
    for w, (ax, ay), s in zip(weights, points, seen):
        ax, ay, bx, by = ax - px, ay - py, s.x - wx, s.y - wy
        dot += w * (ax * bx + ay * by)
        cross += w * (ax * by - ay * bx)
    heading = math.atan2(cross, dot)
    c, si = math.cos(heading), math.sin(heading)
    return wx - (c * px - si * py), wy - (si * px + c * py), heading


def mismatch(seen, camera):
    """How badly the camera pose (x, y, heading) explains the sightings: the sum of each
    bearing's and distance's error squared, in units of how far off each may be."""
    cx, cy, heading = camera
    total = 0.0
    for s in seen:
        dx, dy = s.x - cx, s.y - cy
        bearing = wrap(math.degrees(math.atan2(dy, dx) - heading - s.bearing))
        total += (math.radians(bearing) / BEARING_ERROR) ** 2 + ((math.hypot(dx, dy) - s.distance) / s.error) ** 2
    return total


def refine(seen, camera, steps=4):
    """Improve a camera pose guess until it explains the sightings best (Gauss-Newton least
    squares: mostly the precise bearings, the distances where the bearings leave room).
    Returns the camera pose and how far off its position may be (metres, one standard deviation)."""
    cx, cy, heading = camera
    spread = math.inf
    for _ in range(steps):
        # The normal equations A . step = b of the linearised problem; A is symmetric.
        axx = axy = axh = ayy = ayh = ahh = bx = by = bh = 0.0
        for s in seen:
            dx, dy = s.x - cx, s.y - cy
            r2 = dx * dx + dy * dy
            r = math.sqrt(r2)
            # The bearing: how far off it is, and how it changes as x, y (and heading, by -1) do.
            off = math.radians(wrap(math.degrees(math.atan2(dy, dx) - heading - s.bearing)))
            w = 1.0 / (BEARING_ERROR * BEARING_ERROR)
            gx, gy = dy / r2, -dx / r2
            axx += w * gx * gx
            axy += w * gx * gy
            ayy += w * gy * gy
            axh -= w * gx
            ayh -= w * gy
            ahh += w
            bx -= w * gx * off
            by -= w * gy * off
            bh += w * off
            # The distance, likewise (the heading does not change it).
            off = r - s.distance
            w = 1.0 / (s.error * s.error)
            gx, gy = -dx / r, -dy / r
            axx += w * gx * gx
            axy += w * gx * gy
            ayy += w * gy * gy
            bx -= w * gx * off
            by -= w * gy * off
        A = ((axx, axy, axh), (axy, ayy, ayh), (axh, ayh, ahh))
        step = solve3(A, (bx, by, bh))
        if step is None:
            break
        cx, cy, heading = cx + step[0], cy + step[1], heading + step[2]
        # The position's uncertainty: the x and y diagonal of A's inverse.
        d = det3(A)
        spread = math.sqrt(max((ayy * ahh - ayh * ayh) / d, 0.0) + max((axx * ahh - axh * axh) / d, 0.0))
    return (cx, cy, heading), spread


def det3(m):
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))


def solve3(A, b):
    """The solution of three linear equations A x = b (Cramer's rule), or None if there is none."""
    d = det3(A)
    if abs(d) < 1e-30:
        return None
    (a, b_, c), (e, f, g), (h, i, j) = A
    x, y, z = b
    return (det3(((x, b_, c), (y, f, g), (z, i, j))) / d,
            det3(((a, x, c), (e, y, g), (h, z, j))) / d,
            det3(((a, b_, x), (e, f, y), (h, i, z))) / d)


# A pose is only as good as what it is worked out from: we would rather know we do not know.
ONE_MARKER = 80       # pixels: one arena marker alone must look at least this big
WITHIN = 0.15         # metres: several must place us to this (one standard deviation) or better


def robot_pose(markers):
    """The robot's Pose worked out from the arena markers in `markers`, or None if they do not
    tell us well enough where we are (or there are none).

    With two or more: guess from the pattern they make (and from the biggest alone), refine
    each guess, and keep the one that explains what we saw best. With one, its
    orientation gives our heading: only a big-looking marker's is good to a few degrees.
    """
    walls = [m for m in markers if m.info.marker_type == "arena"]
    if not walls:
        return None
    if len(walls) == 1:
        if apparent_size(walls[0]) < ONE_MARKER:
            return None
        cx, cy, heading = camera_from_one(walls[0])
    else:
        seen = wall_sightings(walls)
        biggest = max(walls, key=apparent_size)
        guesses = [camera_from_pattern(seen), camera_from_one(biggest)]
        fits = [refine(seen, g) for g in guesses]
        camera, spread = min(fits, key=lambda fit: mismatch(seen, fit[0]))
        if spread > WITHIN:
            return None
        cx, cy, heading = camera
    heading = wrap(math.degrees(heading))
    dx, dy = arena_map.direction(heading)
    return Pose(cx - CAMERA_FORWARD * dx, cy - CAMERA_FORWARD * dy, heading)


def token_sightings(markers, pose, now):
    """A dict code -> Sighting for every token marker in `markers`, seen from `pose` at time `now`.

    A marker on a token's side sits half a token in front of its centre, so we step back along
    the face's direction; a marker on the top is right above the centre. A token often shows
    two faces at once: we average what they say, the bigger-looking one counting far more (its
    distance is better). A top marker is seen slantwise from a camera just above it, and its
    distance is the least sure of all: we use it only for a token that shows no side.
    """
    sides, tops = {}, {}
    for m in markers:
        if m.info.marker_type != "token":
            continue
        x, y = marker_position(m, pose)
        if abs(m.orientation.rot_x) < 45:   # a side face (a top face leans far back)
            fx, fy = arena_map.direction(facing_heading(m, pose.heading))
            x -= arena_map.TOKEN_SIZE / 2 * fx
            y -= arena_map.TOKEN_SIZE / 2 * fy
            found = sides
        else:
            found = tops
        found.setdefault(m.info.code, []).append((x, y, apparent_size(m) ** 4, m.info.token_type))
    sightings = {}
    for code, spots in {**tops, **sides}.items():
        total = sum(s[2] for s in spots)
        x = sum(s[0] * s[2] for s in spots) / total
        y = sum(s[1] * s[2] for s in spots) / total
        sightings[code] = Sighting(code, spots[0][3], x, y, now)
    return sightings
