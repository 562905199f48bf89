"""Working out where the robot and the tokens are from what R.see() returns.

One arena marker is enough to place the robot: we know where that marker is on the wall
(arena_map.wall_marker), how far away it is (marker.dist), in which direction (marker.rot_y) and
how much it is turned away from us (marker.orientation.rot_y). Once we know where the robot is,
each token marker gives the token's position in the arena too.

Headings are degrees anticlockwise from east (see arena_map). The camera reports angles the
other way round (rot_y is positive to the RIGHT), so watch the signs below.
"""

import math
from collections import namedtuple

import arena_map

CAMERA_FORWARD = 0.20   # the camera sits on the front face, 20 cm ahead of the robot's centre

Pose = namedtuple("Pose", "x y heading")                 # the robot's centre, metres and degrees
Sighting = namedtuple("Sighting", "code kind x y time")  # a token's centre when we last saw it


def wrap(angle):
    """An angle in degrees brought into -180..180."""
    return (angle + 180.0) % 360.0 - 180.0


def flat_distance(marker):
    """Distance to the marker measured along the floor (dist is the straight line, which also
    climbs or drops between the camera's height and the marker's)."""
    return marker.dist * math.cos(math.radians(marker.centre.polar.rot_x))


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


def robot_pose(markers):
    """The robot's Pose worked out from the arena markers in `markers`, or None if there are none.

    Each arena marker gives the robot's heading (the marker's known facing, turned by how the
    camera sees it) and then its position (step back from the marker along the line of sight).
    With several markers we average them.
    """
    walls = [m for m in markers if m.info.marker_type == "arena"]
    if not walls:
        return None
    # Average headings as vectors, so that 179 and -179 average to 180, not 0.
    sum_x = sum_y = 0.0
    for m in walls:
        _, facing = arena_map.wall_marker(m.info.code)
        heading = facing + 180.0 + m.orientation.rot_y
        dx, dy = arena_map.direction(heading)
        sum_x, sum_y = sum_x + dx, sum_y + dy
    heading = math.degrees(math.atan2(sum_y, sum_x))
    xs, ys = [], []
    for m in walls:
        (mx, my), _ = arena_map.wall_marker(m.info.code)
        dx, dy = arena_map.direction(heading - m.rot_y)
        d = flat_distance(m)
        # Step back from the marker to the camera, then from the camera to the robot's centre.
        fx, fy = arena_map.direction(heading)
        xs.append(mx - d * dx - CAMERA_FORWARD * fx)
        ys.append(my - d * dy - CAMERA_FORWARD * fy)
    return Pose(sum(xs) / len(xs), sum(ys) / len(ys), heading)


def token_sightings(markers, pose, now):
    """A dict code -> Sighting for every token marker in `markers`, seen from `pose` at time `now`.

    A marker on a token's side sits half a token in front of its centre, so we step back along
    the face's direction; a marker on the top is right above the centre. A token often shows
    two faces at once: we average what they say.
    """
    found = {}
    for m in markers:
        if m.info.marker_type != "token":
            continue
        x, y = marker_position(m, pose)
        if abs(m.orientation.rot_x) < 45:   # a side face (a top face leans far back)
            fx, fy = arena_map.direction(facing_heading(m, pose.heading))
            x -= arena_map.TOKEN_SIZE / 2 * fx
            y -= arena_map.TOKEN_SIZE / 2 * fy
        found.setdefault(m.info.code, []).append((x, y, m.info.token_type))
    sightings = {}
    for code, spots in found.items():
        x = sum(s[0] for s in spots) / len(spots)
        y = sum(s[1] for s in spots) / len(spots)
        sightings[code] = Sighting(code, spots[0][2], x, y, now)
    return sightings

