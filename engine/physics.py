"""The pymunk world of one match (SPEC section 6): walls, tokens, robots and their drive.

Top-down 2D physics in metres, kilograms and seconds, at a fixed step of 1/64 s. There is no
gravity in the plane; the carpet is modelled the standard Chipmunk top-down way (as in pymunk's
tank example): every token is tied to the static body by a PivotJoint and a GearJoint with no
position correction (max_bias = 0) whose force limits are the sliding friction force and torque,
so anything not pushed stops almost at once. A robot is instead tied the same way to its own
kinematic control body, which is moved every step at the velocity its wheels ask for; the force
limits are the wheels' traction, so robots push tokens and each other and are stopped by walls.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple, Sequence

import numpy as np
import pymunk
import pymunk.batch

from robocon.engine.arena import box_corners, start_pose
from robocon.formats.records import BodyKind
from robocon.formats.units import STEP

if TYPE_CHECKING:
    from robocon.engine.config import ArenaConfig, RobotConfig

GRAVITY = 9.81            # m/s^2, for the friction force limits
WHEEL_GRIP = 1.0          # rubber wheels on carpet: traction = WHEEL_GRIP * m * g
CARPET_GRIP = 0.8         # a token sliding on carpet: friction = CARPET_GRIP * m * g
# Mean distance of a square's points from its centre, per unit side: a sliding square's
# friction torque is force * this * side.
SQUARE_LEVER = (math.sqrt(2) + math.log(1 + math.sqrt(2))) / 6
SURFACE_FRICTION = 0.6    # per shape; Chipmunk multiplies the two shapes' values in a contact
WALL_THICKNESS = 1.0      # m; far thicker than anything moves in a step, so nothing tunnels
TOUCH_GAP = 0.005         # m; SPEC 2 "controlled": in contact or a gap under 5 mm

# Chipmunk's defaults assume pixels: collision_slop 0.1 would allow 10 cm of overlap here.
# 0.5 mm of resting overlap is invisible, well under TOUCH_GAP, and still large enough that
# resting contacts do not jitter in and out of existence from one step to the next.
COLLISION_SLOP = 0.0005
# The hardest case for the iterative solver is a light token squeezed between a heavy robot
# and a wall (mass ratio 30:1): driven in at full speed, the token sinks 20 mm into the wall
# on impact with the default 10 iterations before it is pushed back out. 20 iterations halve
# that (about 11 mm, gone within 0.3 s) for about 7 us more per step; more buys little
# (30: 8 mm). Bodies at rest end inside the floor either way (see _add_walls).
ITERATIONS = 20
# Twice the slop: bodies pressed against a wall come to rest 0.5 mm inside the floor's edge.
WALL_INSET = 2 * COLLISION_SLOP

_POSE_FIELDS = pymunk.batch.BodyFields.POSITION | pymunk.batch.BodyFields.ANGLE
_VELOCITY_FIELDS = pymunk.batch.BodyFields.VELOCITY | pymunk.batch.BodyFields.ANGULAR_VELOCITY


def _batch_columns(fields, set_body) -> list[int]:
    """Where pymunk.batch puts (vector x, vector y, scalar) for `fields` in each record: pymunk 7.3
    packs the vector first, 7.4 the scalar first. Found by reading back a probe body."""
    space = pymunk.Space()
    body = pymunk.Body(1.0, 1.0)
    set_body(body)
    space.add(body, pymunk.Circle(body, 1.0))
    buffer = pymunk.batch.Buffer()
    pymunk.batch.get_space_bodies(space, fields, buffer)
    row = np.frombuffer(buffer.float_buf(), dtype=np.float64).tolist()
    return [row.index(1.0), row.index(2.0), row.index(3.0)]


def _probe_pose(body):
    body.position, body.angle = (1.0, 2.0), 3.0


def _probe_velocity(body):
    body.velocity, body.angular_velocity = (1.0, 2.0), 3.0


_POSE_COLUMNS = _batch_columns(_POSE_FIELDS, _probe_pose)
_VELOCITY_COLUMNS = _batch_columns(_VELOCITY_FIELDS, _probe_velocity)


class BodyInfo(NamedTuple):
    """What a moving body is: kind 'robot' or 'token', ident (zone for robots, marker code for
    tokens) and its box: length (along its heading), width, height in metres, mass in kg."""

    kind: str
    ident: int
    length: float
    width: float
    height: float
    mass: float


class World:
    """One match's pymunk scene: immovable walls, tokens, robots; fixed step 1/64 s.

    Every per-body array has one row per entry of ``bodies``: robots first (in the order
    given, which is zone order), then tokens in arena order.
    """

    DT = STEP

    def __init__(self, arena: ArenaConfig, robots: Sequence[tuple[int, RobotConfig]]):
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.iterations = ITERATIONS
        space.collision_slop = COLLISION_SLOP
        self._space = space
        self._add_walls(arena.size)

        infos: list[BodyInfo] = []
        self._bodies: list[pymunk.Body] = []
        self._controls: list[pymunk.Body] = []
        self._axles: list[float] = []
        joints: list[pymunk.Constraint] = []

        # Bodies are added robots, tokens, then control bodies: pymunk.batch reads bodies in
        # the order they were added, so the first len(bodies) rows are exactly ours.
        for zone, config in robots:
            body_size = config.body
            length, width, mass = body_size.length, body_size.width, body_size.mass
            body = self._add_box(length, width, mass, start_pose(arena, zone, config.start))
            infos.append(BodyInfo(BodyKind.ROBOT, zone, length, width, body_size.height, mass))
            control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            control.position = body.position
            control.angle = body.angle
            traction = WHEEL_GRIP * mass * GRAVITY
            # The two wheels sit axle/2 either side of the centre, each with half the traction.
            joints += _velocity_joints(control, body, traction, traction * config.drive.axle / 2)
            self._controls.append(control)
            self._axles.append(config.drive.axle)

        size, mass = arena.token_size, arena.token_mass
        friction = CARPET_GRIP * mass * GRAVITY
        for token in arena.tokens:
            body = self._add_box(size, size, mass, (token.x, token.y, math.radians(token.heading)))
            infos.append(BodyInfo(BodyKind.TOKEN, token.code, size, size, size, mass))
            joints += _velocity_joints(space.static_body, body, friction, friction * SQUARE_LEVER * size)

        space.add(*self._controls, *joints)
        self.bodies: tuple[BodyInfo, ...] = tuple(infos)
        self._n = len(infos)
        self._n_robots = len(self._controls)
        self._speed = [0.0] * self._n_robots      # commanded forward speed, m/s
        self._driven = [False] * self._n_robots   # control body has a nonzero velocity set
        self._buffer = pymunk.batch.Buffer()
        self._poses: np.ndarray | None = None     # cache, valid until the next step/teleport

        # Sizes for touching(): half length/width of every robot and of a token, and the
        # radii of their bounding circles.
        self._robot_half = [(b.length / 2, b.width / 2) for b in infos[: self._n_robots]]
        self._robot_radius = np.array([math.hypot(*h) for h in self._robot_half])
        self._token_half = size / 2
        self._token_radius = math.hypot(size / 2, size / 2)

    def _add_walls(self, arena_size: float) -> None:
        """Four thick static boxes around the floor, overlapping at the corners so that no
        seam exists. Their faces stand WALL_INSET inside the floor's edges: a body pressed
        against a wall settles COLLISION_SLOP deep into it (approaching from deeper, after an
        impact), so it comes to rest just inside the floor and counts as within it."""
        h, t = arena_size / 2 - WALL_INSET, WALL_THICKNESS
        boxes = (
            (-h - t, -h - t, -h, h + t),   # west
            (h, -h - t, h + t, h + t),     # east
            (-h - t, h, h + t, h + t),     # north
            (-h - t, -h - t, h + t, -h),   # south
        )
        static = self._space.static_body
        for x0, y0, x1, y1 in boxes:
            wall = pymunk.Poly(static, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
            wall.friction = SURFACE_FRICTION
            wall.elasticity = 0.0
            self._space.add(wall)

    def _add_box(self, length: float, width: float, mass: float, pose) -> pymunk.Body:
        body = pymunk.Body(mass, pymunk.moment_for_box(mass, (length, width)))
        body.position = (pose[0], pose[1])
        body.angle = pose[2]
        shape = pymunk.Poly.create_box(body, (length, width))
        shape.friction = SURFACE_FRICTION
        shape.elasticity = 0.0
        self._space.add(body, shape)
        self._bodies.append(body)
        return body

    def set_wheels(self, robot_index: int, left: float, right: float) -> None:
        """Set the target ground speeds (m/s) of a robot's left and right wheels, held until
        changed: it goes forward at their mean and turns at (right - left) / axle rad/s
        about its centre, anticlockwise when right > left."""
        if not 0 <= robot_index < self._n_robots:
            raise IndexError(f"no robot with index {robot_index}")
        self._speed[robot_index] = (left + right) / 2
        self._controls[robot_index].angular_velocity = (right - left) / self._axles[robot_index]

    def step(self) -> None:
        """Advance the world by one DT."""
        if self._n_robots:
            # The control body moves at the wheels' forward speed along the robot's heading.
            headings = self._pose_rows()[: self._n_robots, 2].tolist()
            for i, theta in enumerate(headings):
                speed = self._speed[i]
                if speed != 0.0:
                    self._controls[i].velocity = (speed * math.cos(theta), speed * math.sin(theta))
                    self._driven[i] = True
                elif self._driven[i]:
                    self._controls[i].velocity = (0.0, 0.0)
                    self._driven[i] = False
        self._space.step(self.DT)
        self._poses = None

    def poses(self) -> np.ndarray:
        """(n, 3) x, y, theta of every body, theta in (-pi, pi]; a fresh array."""
        rows = self._pose_rows()
        out = rows.copy()
        out[:, 2] = math.pi - np.remainder(math.pi - rows[:, 2], math.tau)
        return out

    def velocities(self) -> np.ndarray:
        """(n, 3) vx, vy (m/s) and omega (rad/s, anticlockwise) of every body; a fresh array."""
        buffer = self._buffer
        buffer.clear()
        pymunk.batch.get_space_bodies(self._space, _VELOCITY_FIELDS, buffer)
        return np.frombuffer(buffer.float_buf(), dtype=np.float64).reshape(-1, 3)[: self._n, _VELOCITY_COLUMNS]

    def touching(self) -> list[tuple[int, int]]:
        """Sorted (robot_index, token_index) body-index pairs whose boxes overlap or are less
        than 5 mm apart (SPEC 2 "controlled"), computed exactly from the current poses."""
        nr = self._n_robots
        if nr == 0 or self._n == nr:
            return []
        poses = self._pose_rows()
        robots, tokens = poses[:nr], poses[nr:]
        # Only pairs whose bounding circles come within the gap can touch.
        dx = robots[:, None, 0] - tokens[None, :, 0]
        dy = robots[:, None, 1] - tokens[None, :, 1]
        reach = self._robot_radius[:, None] + self._token_radius + TOUCH_GAP
        candidates = np.argwhere(dx * dx + dy * dy < reach * reach).tolist()
        if not candidates:
            return []
        # Each candidate pair's boxes, each in the other's frame: all corners in one call.
        half = self._token_half
        frames, lengths, widths = [], [], []
        for r, t in candidates:
            rx, ry, rth = poses[r].tolist()
            tx, ty, tth = tokens[t].tolist()
            hl, hw = self._robot_half[r]
            frames += [_in_frame_of(rx, ry, rth, tx, ty, tth), _in_frame_of(tx, ty, tth, rx, ry, rth)]
            lengths += [2 * half, 2 * hl]
            widths += [2 * half, 2 * hw]
        corners = box_corners(frames, lengths, widths).tolist()
        pairs = []
        for k, (r, t) in enumerate(candidates):
            hl, hw = self._robot_half[r]
            if _boxes_within(corners[2 * k], hl, hw, corners[2 * k + 1], half, half, TOUCH_GAP):
                pairs.append((r, t + nr))
        return pairs

    def teleport(self, index: int, x: float, y: float, theta: float) -> None:
        """Put body ``index`` at (x, y) with heading theta (radians), at rest."""
        body = self._bodies[index]
        body.position = (x, y)
        body.angle = theta
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        self._space.reindex_shapes_for_body(body)
        self._poses = None

    def _pose_rows(self) -> np.ndarray:
        """The batch-read (n, 3) x, y, raw angle of every body, cached until the next step."""
        if self._poses is None:
            buffer = self._buffer
            buffer.clear()
            pymunk.batch.get_space_bodies(self._space, _POSE_FIELDS, buffer)
            rows = np.frombuffer(buffer.float_buf(), dtype=np.float64).reshape(-1, 3)
            self._poses = rows[: self._n, _POSE_COLUMNS]
        return self._poses


def _velocity_joints(anchor: pymunk.Body, body: pymunk.Body, max_force: float, max_torque: float):
    """A pivot and a gear joint that pull ``body``'s velocity and spin towards ``anchor``'s
    with at most ``max_force`` and ``max_torque``, never correcting position (max_bias 0)."""
    pivot = pymunk.PivotJoint(anchor, body, (0, 0), (0, 0))
    pivot.max_bias = 0.0
    pivot.max_force = max_force
    gear = pymunk.GearJoint(anchor, body, 0.0, 1.0)
    gear.max_bias = 0.0
    gear.max_force = max_torque
    return [pivot, gear]


def _in_frame_of(px, py, pth, qx, qy, qth) -> tuple[float, float, float]:
    """Pose (x, y, theta) q as seen in the frame of pose p."""
    c, s = math.cos(pth), math.sin(pth)
    dx, dy = qx - px, qy - py
    return dx * c + dy * s, dy * c - dx * s, qth - pth


def _boxes_within(b_in_a, ahl, ahw, a_in_b, bhl, bhw, gap: float) -> bool:
    """True if box a and box b overlap or are less than ``gap`` apart, given the corners of each
    in the other's frame (``b_in_a``, ``a_in_b``) and each one's half length and half width.

    Disjoint convex polygons are as far apart as the nearest vertex of one to the other, and a
    point's distance to a box is simple in the box's own frame; overlap is the separating-axis
    test on the four box axes, done with the same corners.
    """
    separated = False
    nearest = math.inf
    for corners, phl, phw in ((b_in_a, ahl, ahw), (a_in_b, bhl, bhw)):
        xs = [x for x, _ in corners]
        ys = [y for _, y in corners]
        if max(xs) < -phl or min(xs) > phl or max(ys) < -phw or min(ys) > phw:
            separated = True
        for x, y in corners:
            ex = abs(x) - phl
            ey = abs(y) - phw
            d = math.hypot(ex if ex > 0.0 else 0.0, ey if ey > 0.0 else 0.0)
            if d < nearest:
                nearest = d
    return not separated or nearest < gap
