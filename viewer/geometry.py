"""Scene geometry for the viewer, as plain numpy: box instances placed from body poses, colours,
camera frusta and beams. No viser here, so all of it can be tested by hand.

Every moving part (robot bodies, their heading arrows and cameras, tokens, their top plates and
highlight halos) is an instance of one unit cube with its own scale, colour and pose relative to
the body that carries it; a frame of the match then becomes one (positions, orientations) pair of
arrays for the whole scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from robocon.formats import units
from robocon.formats.records import Arena, Body, BodyKind, CameraMount, Scene, SeeCamera, SeeRecord
from robocon.formats.units import GOLD_CODES, token_owner

HIDDEN_Z = -50.0  # where instances of bodies with no pose yet are put
HALO_COLOUR = (0.0, 0.95, 1.0)
GHOST_OPACITY = 0.35  # match b's bodies, drawn over match a's when two matches are compared
SEEN_COLOUR = (0.2, 1.0, 0.35)
REJECTED_COLOUR = (1.0, 0.25, 0.2)
ARROW_COLOUR = (0.08, 0.08, 0.1)
CAMERA_COLOUR = (0.05, 0.05, 0.05)
LENS_COLOUR = (0.35, 0.8, 1.0)
ORE_PLATE_COLOUR = (0.97, 0.97, 0.97)
MARKER_BORDER = (0.97, 0.97, 0.97)
MARKER_BODY = (0.05, 0.05, 0.05)
FLOOR_COLOUR = (70, 78, 74)
GROUND_COLOUR = (200, 202, 205)
WALL_COLOUR = (196, 170, 132)
WALL_THICKNESS, WALL_HEIGHT = 0.05, 0.32
VIEW_FOV = math.radians(75.0)  # the viewer's vertical field of view (viser's default)
# The camera that follows a robot: metres behind it and above the floor, and the point it looks at
# (metres ahead of the robot, height).
FOLLOW_CAMERA = {"back": 1.6, "height": 1.3, "ahead": 0.4, "look_height": 0.1}
FRUSTUM_DEPTH = 1.5  # metres drawn of a camera's field of view
class Intrinsics(NamedTuple):
    width: int
    height: int
    fx: float
    fy: float


# For a camera that has no see() yet: the Pi camera at see()'s default resolution.
DEFAULT_INTRINSICS = Intrinsics(*units.CAMERA_RESOLUTION, *units.PI_CAMERA_FOCAL_LENGTHS[units.CAMERA_RESOLUTION])


def unit_cube() -> tuple[np.ndarray, np.ndarray]:
    """(vertices (8, 3) float32, faces (12, 3) uint32) of a cube of side 1 centred on the origin,
    faces wound anticlockwise seen from outside."""
    v = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)], np.float32)
    # Vertex index = 4*ix + 2*iy + iz.
    quads = [(0, 1, 3, 2), (4, 6, 7, 5),  # -x, +x
             (0, 4, 5, 1), (2, 3, 7, 6),  # -y, +y
             (0, 2, 6, 4), (1, 5, 7, 3)]  # -z, +z
    faces = []
    for a, b, c, d in quads:
        faces += [(a, b, c), (a, c, d)]
    return v, np.asarray(faces, np.uint32)


def yaw_quaternions(yaw: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """(N, 4) wxyz quaternions of rotations by yaw (radians) about +z."""
    yaw = np.asarray(yaw, np.float64)
    if out is None:
        out = np.zeros(yaw.shape + (4,), np.float32)
    out[..., 0] = np.cos(yaw * 0.5)
    out[..., 3] = np.sin(yaw * 0.5)
    return out


def token_colour(code: int) -> tuple[float, float, float]:
    """Body colour of a token: ore grey, gold gold."""
    return units.token_colour(int(code))


def token_team(code: int) -> int | None:
    """Owner team of a gold token, None for ore (or any other code a file may hold)."""
    code = int(code)
    return token_owner(code) if code in GOLD_CODES else None


def team_colour(zone: int) -> tuple[float, float, float]:
    return units.team_colour(int(zone))


@dataclass
class Instances:
    """Box instances carried by bodies. Arrays have one row per instance."""

    body: np.ndarray  # int64 index of the carrying body (pose index)
    offset: np.ndarray  # float64 (N, 3): x forward, y left in the body frame; z above the floor
    yaw: np.ndarray  # float64 (N,) extra yaw relative to the body
    scale: np.ndarray  # float32 (N, 3) box size
    colour: np.ndarray  # uint8 (N, 3)
    halo_of: dict[int, int]  # body index -> its halo instance (tokens)
    halo_scale: dict[int, np.ndarray]  # body index -> halo size when shown

    def __len__(self) -> int:
        return len(self.body)

    def place(self, poses: np.ndarray, positions: np.ndarray, wxyzs: np.ndarray) -> None:
        """Fill positions (N, 3) and wxyzs (N, 4) from one frame of body poses (n_bodies, 3:
        x, y, theta); bodies without a pose (NaN) are moved out of sight."""
        p = poses[self.body].astype(np.float64)
        missing = np.isnan(p).any(axis=1)
        if missing.any():
            p[missing] = 0.0
        c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
        dx, dy = self.offset[:, 0], self.offset[:, 1]
        positions[:, 0] = p[:, 0] + c * dx - s * dy
        positions[:, 1] = p[:, 1] + s * dx + c * dy
        positions[:, 2] = self.offset[:, 2]
        if missing.any():
            positions[missing, 2] = HIDDEN_Z
        yaw_quaternions(p[:, 2] + self.yaw, wxyzs)

    def scales_with_halos(self, shown: frozenset | set) -> np.ndarray:
        """Instance scales with the halos of the bodies in `shown` visible and the others hidden."""
        scale = self.scale.copy()
        for body, inst in self.halo_of.items():
            if body in shown:
                scale[inst] = self.halo_scale[body]
        return scale


def _rgb8(rgb) -> tuple[int, int, int]:
    return tuple(int(round(255 * max(0.0, min(1.0, float(c))))) for c in rgb)


def build_instances(scene: Scene) -> Instances:
    """The box instances of every body in a scene (body order = pose order)."""
    cameras = {r.zone: r.camera for r in scene.robots}
    rows: list[tuple] = []  # (body, dx, dy, z, yaw, sx, sy, sz, rgb)
    halo_of, halo_scale = {}, {}
    for b, body in enumerate(scene.bodies):
        L, W, H = float(body.length), float(body.width), float(body.height)
        ident = body.ident
        if body.kind == BodyKind.ROBOT:
            rows.append((b, 0.0, 0.0, H / 2, 0.0, L, W, H, team_colour(ident)))
            # Heading arrow on the roof: a shaft and a diamond head pointing along +x.
            rows.append((b, -0.1 * L, 0.0, H + 0.004, 0.0, 0.5 * L, 0.12 * W, 0.006, ARROW_COLOUR))
            head = 0.3 * min(L, W)
            rows.append((b, 0.18 * L, 0.0, H + 0.004, math.pi / 4, head, head, 0.006, ARROW_COLOUR))
            cam = cameras.get(ident)
            ch = float(cam.height) if cam is not None else 0.2
            cf = float(cam.forward) if cam is not None else L / 2
            rows.append((b, cf - 0.015, 0.0, ch, 0.0, 0.04, 0.08, 0.05, CAMERA_COLOUR))
            rows.append((b, cf + 0.01, 0.0, ch, 0.0, 0.02, 0.035, 0.035, LENS_COLOUR))
            if ch > H + 0.025:  # a mast up to a camera above the roof
                rows.append((b, cf - 0.015, 0.0, (H + ch) / 2, 0.0, 0.02, 0.02, ch - H, CAMERA_COLOUR))
        else:
            rows.append((b, 0.0, 0.0, H / 2, 0.0, L, W, H, token_colour(ident)))
            team = token_team(ident)
            plate = ORE_PLATE_COLOUR if team is None else team_colour(team)
            rows.append((b, 0.0, 0.0, H + 0.002, 0.0, 0.8 * L, 0.8 * W, 0.004, plate))
            halo_of[b] = len(rows)
            halo_scale[b] = np.array([1.9 * L, 1.9 * W, 0.003], np.float32)
            rows.append((b, 0.0, 0.0, 0.0025, 0.0, 0.0, 0.0, 0.0, HALO_COLOUR))
    n = len(rows)
    return Instances(
        body=np.array([r[0] for r in rows], np.int64).reshape(n),
        offset=np.array([r[1:4] for r in rows], np.float64).reshape(n, 3),
        yaw=np.array([r[4] for r in rows], np.float64).reshape(n),
        scale=np.array([r[5:8] for r in rows], np.float32).reshape(n, 3),
        colour=np.array([_rgb8(r[8]) for r in rows], np.uint8).reshape(n, 3),
        halo_of=halo_of,
        halo_scale=halo_scale,
    )


@dataclass(frozen=True)
class Box:
    """A static box of the arena: its name, centre, size (x, y, z) and colour (0-255)."""

    name: str
    position: tuple[float, float, float]
    size: tuple[float, float, float]
    colour: tuple[int, int, int]
    shadow: bool = True  # whether it casts a shadow


def arena_boxes(arena: Arena) -> list[Box]:
    """The boxes of the arena: the floor, the ground around it, the four walls and the zones in
    their team colours (the wall markers are in wall_marker_instances)."""
    size, t = float(arena.size), WALL_THICKNESS
    half = size / 2
    out = [Box("floor", (0.0, 0.0, -0.01), (size, size, 0.02), FLOOR_COLOUR, False),
           Box("ground", (0.0, 0.0, -0.03), (size + 4, size + 4, 0.01), GROUND_COLOUR, False)]
    for name, x, y, sx, sy in (("west", -half - t / 2, 0.0, t, size + 2 * t),
                               ("east", half + t / 2, 0.0, t, size + 2 * t),
                               ("north", 0.0, half + t / 2, size, t),
                               ("south", 0.0, -half - t / 2, size, t)):
        out.append(Box(f"walls/{name}", (x, y, WALL_HEIGHT / 2), (sx, sy, WALL_HEIGHT), WALL_COLOUR))
    for z in arena.zones:
        x0, y0, x1, y1 = (float(v) for v in z.rect)
        out.append(Box(f"zones/{z.zone}", ((x0 + x1) / 2, (y0 + y1) / 2, 0.002), (x1 - x0, y1 - y0, 0.004),
                       _rgb8(team_colour(z.zone)), False))
    return out


def label_anchor_heights(scene: Scene) -> np.ndarray:
    """Height of each body's label above the floor: just over its roof."""
    return np.array([float(b.height) + (0.12 if b.kind == BodyKind.ROBOT else 0.03) for b in scene.bodies],
                    np.float64)


# -- cameras and beams ---------------------------------------------------------------------


def overview_camera(arena_size: float, aspect: float, vfov: float, elevation_deg: float = 58.0,
                    margin: float = 1.04) -> tuple[tuple, tuple]:
    """(position, look_at) of a camera south of the arena, looking down at `elevation_deg`, as
    close as it can be with the whole arena and its walls inside a view of vertical field of view
    `vfov` (radians) and width/height `aspect` (with `margin` to spare)."""
    half = arena_size / 2 + 0.05
    corners = np.array([(x, y, z) for x in (-half, half) for y in (-half, half) for z in (0.0, 0.32)])
    look_at = np.array([0.0, -0.15 * half, 0.0])
    e = math.radians(elevation_deg)
    back = np.array([0.0, -math.cos(e), math.sin(e)])  # from the look-at point towards the camera
    forward, right = -back, np.array([1.0, 0.0, 0.0])
    up = np.cross(right, forward)
    tan_v = math.tan(vfov / 2) / margin
    tan_h = tan_v * max(aspect, 1e-3)

    def fits(d: float) -> bool:
        rel = corners - (look_at + d * back)
        depth = rel @ forward
        if (depth <= 0.05).any():
            return False
        return bool((np.abs(rel @ right) / depth <= tan_h).all() and (np.abs(rel @ up) / depth <= tan_v).all())

    lo, hi = 0.5, 200.0
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if fits(mid) else (mid, hi)
    position = look_at + hi * back
    return tuple(float(v) for v in position), tuple(float(v) for v in look_at)


def follow_camera(pose) -> tuple[tuple, tuple]:
    """(position, look_at) of the camera following a robot at pose (x, y, theta)."""
    x, y, th = (float(v) for v in pose)
    c, s, f = math.cos(th), math.sin(th), FOLLOW_CAMERA
    return ((x - f["back"] * c, y - f["back"] * s, f["height"]),
            (x + f["ahead"] * c, y + f["ahead"] * s, f["look_height"]))


def camera_axes(heading: float, pitch_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(forward, right, up) unit vectors in the world of a camera looking along `heading`
    (radians anticlockwise from +x) tilted up by `pitch_deg`."""
    h, p = float(heading), math.radians(float(pitch_deg))
    forward = np.array([math.cos(p) * math.cos(h), math.cos(p) * math.sin(h), math.sin(p)])
    right = np.array([math.sin(h), -math.cos(h), 0.0])
    up = np.cross(right, forward)
    return forward, right, up


def robot_camera(pose: np.ndarray, camera: CameraMount | None) -> tuple[np.ndarray, float, float]:
    """(world position, heading, pitch degrees) of a robot's camera from its pose (x, y, theta)
    and its scene camera (None: 0.2 m up and ahead, level)."""
    x, y, th = (float(v) for v in pose)
    f, height, pitch = (0.2, 0.2, 0.0) if camera is None else (camera.forward, camera.height, camera.pitch)
    pos = np.array([x + f * math.cos(th), y + f * math.sin(th), float(height)])
    return pos, th, float(pitch)


def vertical_fov(intrinsics) -> float:
    """Vertical field of view (radians) of a pinhole camera with .height and .fy in pixels."""
    return 2.0 * math.atan(float(intrinsics.height) / 2.0 / float(intrinsics.fy))


IMAGE_DEPTH = 0.1  # m in front of the lens where the robot-camera view draws its image frame
MASK_COLOUR = (16, 18, 20)
MASK_OPACITY = 0.85
FRAME_COLOUR = (34, 184, 207)  # cyan: no body, zone or sky has it, so the image's edge shows on any ground


def camera_view_fov(intrinsics, aspect: float) -> float:
    """The vertical field of view (radians) that shows a camera's whole image, and no more along
    its tighter side, in a canvas of width/height `aspect`: the camera's own where the canvas is
    wider than the image (4:3), more where it is narrower, so the sides fit."""
    w, h = float(intrinsics.width), float(intrinsics.height)
    tan_v, tan_h = h / 2 / float(intrinsics.fy), w / 2 / float(intrinsics.fx)
    return 2.0 * math.atan(max(tan_v, tan_h / max(float(aspect), 1e-3)))


def camera_wxyz(heading: float, pitch_deg: float) -> tuple[float, float, float, float]:
    """The orientation (w, x, y, z) of a camera frame (x forward, y left, z up) looking along
    `heading` (radians) tilted up by `pitch_deg`: a turn about z, then about the new y."""
    h, a = float(heading) / 2, -math.radians(float(pitch_deg)) / 2
    c1, s1, c2, s2 = math.cos(h), math.sin(h), math.cos(a), math.sin(a)
    return (c1 * c2, -s1 * s2, c1 * s2, s1 * c2)


def image_point(intrinsics, u: float, v: float, depth: float = IMAGE_DEPTH) -> tuple[float, float, float]:
    """Where pixel (u, v) of a camera's image lies, `depth` metres in front of the lens, in the
    camera frame (x forward, y left, z up)."""
    w, h = float(intrinsics.width), float(intrinsics.height)
    return (depth, -depth * (u - w / 2) / float(intrinsics.fx), -depth * (v - h / 2) / float(intrinsics.fy))


def image_frame(intrinsics, depth: float = IMAGE_DEPTH, margin: float = 30.0
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frame segments (4, 2, 3), mask vertices (16, 3), mask faces (8, 3)) in the camera frame:
    the border of the image, and four dark bands around it reaching `margin` times its size
    beyond it, so what the camera did not see is shaded."""
    w, h = float(intrinsics.width), float(intrinsics.height)
    corners = [image_point(intrinsics, u, v, depth) for u, v in ((0, 0), (w, 0), (w, h), (0, h))]
    segs = np.asarray([(corners[k], corners[(k + 1) % 4]) for k in range(4)], np.float32)
    _, y0, z0 = corners[0]  # top-left: +y (left), +z (up)
    Y, Z = margin * abs(y0), margin * abs(z0)
    bands = [(y0, Y, -Z, Z), (-Y, -y0, -Z, Z), (-y0, y0, z0, Z), (-y0, y0, -Z, -z0)]  # left, right, top, bottom
    verts, faces = [], []
    for ya, yb, za, zb in bands:
        k = len(verts)
        verts += [(depth, ya, za), (depth, yb, za), (depth, yb, zb), (depth, ya, zb)]
        faces += [(k, k + 1, k + 2), (k, k + 2, k + 3)]
    return segs, np.asarray(verts, np.float32), np.asarray(faces, np.uint32)


def image_outlines(record: SeeRecord, depth: float = IMAGE_DEPTH) -> np.ndarray:
    """(N, 2, 3) segments in the camera frame of the outline in the image of every marker a see()
    returned (its corners in pixels, as the camera saw them)."""
    segs = []
    for m in record.seen:
        corners = m.get("corners_px") or []
        if len(corners) != 4:
            continue
        pts = [image_point(record.camera, float(u), float(v), depth * 0.999) for u, v in corners]
        segs += [(pts[k], pts[(k + 1) % 4]) for k in range(4)]
    return np.asarray(segs, np.float32).reshape(-1, 2, 3)


def frustum_segments(camera: SeeCamera, depth: float = FRUSTUM_DEPTH) -> np.ndarray:
    """(8, 2, 3) line segments of a camera's field of view: four edges from the lens to the image
    corners at `depth` metres along the view, and the rectangle joining them."""
    pos = np.asarray(camera.position, np.float64)
    forward, right, up = camera_axes(camera.heading, camera.pitch)
    w, h = float(camera.width), float(camera.height)
    fx, fy = float(camera.fx), float(camera.fy)
    corners = []
    for u, v in ((0.0, 0.0), (w, 0.0), (w, h), (0.0, h)):  # image corners, clockwise from top-left
        xc, yc = (u - w / 2) / fx, -(v - h / 2) / fy
        corners.append(pos + depth * (forward + xc * right + yc * up))
    segs = [(pos, c) for c in corners] + [(corners[k], corners[(k + 1) % 4]) for k in range(4)]
    return np.asarray(segs, np.float32)


def beam_segments(records: list[SeeRecord], *, from_camera: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(segments (N, 2, 3) float32, colours (N, 2, 3) uint8) for see() records: each camera's
    frustum in its team colour, a green line to every marker returned, a red X on every rejected
    one. from_camera=False leaves out what starts at the lens (the frustum and the lines): the
    view from that camera itself."""
    segs, cols = [], []
    for rec in records:
        cam = rec.camera
        colour = _rgb8(team_colour(rec.zone))
        f = frustum_segments(cam)
        if from_camera:
            segs.append(f)
            cols.append(np.tile(np.array(colour, np.uint8), (len(f), 2, 1)))
        pos = np.asarray(cam.position, np.float32)
        seen = [m["world"] for m in rec.seen] if from_camera else []
        if seen:
            ends = np.asarray(seen, np.float32).reshape(-1, 1, 3)
            segs.append(np.concatenate([np.broadcast_to(pos, ends.shape), ends], axis=1))
            cols.append(np.tile(np.array(_rgb8(SEEN_COLOUR), np.uint8), (len(seen), 2, 1)))
        rejected = [m["world"] for m in rec.rejected]
        if rejected:
            # An upright X on every rejected marker, facing +x and +y alike.
            c = np.asarray(rejected, np.float64)[:, None, None, :]
            d = 0.06 / 2
            arms = np.array([[(-d, -d, -d), (d, d, d)], [(-d, d, d), (d, -d, -d)]])
            x = (c + arms).reshape(-1, 2, 3).astype(np.float32)
            segs.append(x)
            cols.append(np.tile(np.array(_rgb8(REJECTED_COLOUR), np.uint8), (len(x), 2, 1)))
    if not segs:
        return np.zeros((0, 2, 3), np.float32), np.zeros((0, 2, 3), np.uint8)
    return np.concatenate(segs).astype(np.float32), np.concatenate(cols).astype(np.uint8)


LABEL_CLUSTER = 0.5  # m: labels of markers closer than this on the floor are one label, a line each
FACE_WORDS = {"top": "top", "+x": "side", "-x": "side", "+y": "side", "-y": "side", "wall": ""}
REASON_WORDS = {"outside image": "partly outside the image"}


def reason_text(m: dict, bodies=(), min_pixels: float | None = None) -> str:
    """Why a marker was not returned, in words: "occluded by robot 1", "too small (33 px, needs
    40)", "blurred", "partly outside the image"."""
    reason = str(m.get("reason") or "rejected")
    by = m.get("by")
    text = REASON_WORDS.get(reason, reason)
    if reason == "occluded" and by is not None:
        if 0 <= int(by) < len(bodies):
            text += f" by {bodies[int(by)].kind} {bodies[int(by)].ident}"
        else:
            text += f" by body {by}"
    elif reason == "too small" and m.get("pixels") is not None:
        need = f", needs {min_pixels:g}" if min_pixels is not None else ""
        text += f" ({float(m['pixels']):.0f} px{need})"
    return text


def rejected_labels(records: list[SeeRecord], bodies: list[Body] = (), min_pixels=None, *,
                    robot_names: bool = False) -> list[tuple[str, tuple[float, float, float]]]:
    """(text, world position) of the labels of the markers see() records did not return: one per
    token, naming each of its faces that was rejected and why ("45 side: blurred; top: too small
    (12 px, needs 40)"), one per wall marker; none for a token one of whose faces was returned.
    Markers closer together than LABEL_CLUSTER share one label, a line each, so labels do not lie
    on top of each other. `bodies` (the scene's) name occluders; `min_pixels` (zone -> the
    camera's threshold) completes "too small"; robot_names puts "robot N:" before each line."""
    min_pixels = min_pixels or {}
    items: dict[tuple, dict] = {}  # (zone, body or wall code) -> faces, position
    for rec in records:
        seen = {m.get("body") for m in rec.seen if m.get("body") is not None}
        for m in rec.rejected:
            body = m.get("body")
            if body is not None and body in seen:
                continue
            key = (rec.zone, "token", body) if body is not None else (rec.zone, "wall", m.get("code"))
            item = items.setdefault(key, {"code": m.get("code"), "faces": {}, "world": m["world"]})
            face = FACE_WORDS.get(str(m.get("face")), str(m.get("face") or ""))
            # Of two side faces rejected for the same reason, the one nearest to passing speaks.
            reasons = item["faces"].setdefault(face, {})
            pixels = float(m.get("pixels") or 0.0)
            reason = str(m.get("reason"))
            if reason not in reasons or reasons[reason][0] < pixels:
                reasons[reason] = (pixels, reason_text(m, bodies, min_pixels.get(rec.zone)))
    lines = []
    for (zone, _, _), item in items.items():
        by_face = {face: [text for _, text in reasons.values()] for face, reasons in item["faces"].items()}
        faces = sorted(by_face, key=lambda f: (f != "side", f))
        head = f"robot {zone}: " if robot_names else ""
        if faces == [""]:
            text = f"{head}{item['code']}: " + ", ".join(by_face[""])
        else:
            text = f"{head}{item['code']} " + "; ".join(f"{f}: {', '.join(by_face[f])}" for f in faces)
        lines.append((text, tuple(float(v) for v in item["world"])))
    # Collapse neighbours: greedily, in order of position, into the first label within reach.
    clusters: list[tuple[list[str], tuple]] = []
    for text, (x, y, z) in sorted(lines, key=lambda l: (l[1][0], l[1][1], l[0])):
        for texts, (cx, cy, cz) in clusters:
            if math.hypot(x - cx, y - cy) < LABEL_CLUSTER:
                texts.append(text)
                break
        else:
            clusters.append(([text], (x, y, z)))
    return [("\n".join(sorted(texts)), (x, y, z + 0.05)) for texts, (x, y, z) in clusters]


def wall_marker_instances(arena: Arena) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(codes (M,), positions (2M, 3), wxyzs (2M, 4), scales (2M, 3)) of the wall markers: a white
    bordered square per marker (rows 0..M-1) and its black body in front of it (rows M..2M-1)."""
    markers = arena.wall_markers
    m = len(markers)
    codes = np.array([k.code for k in markers], np.int64)
    pos = np.zeros((2 * m, 3), np.float32)
    scale = np.zeros((2 * m, 3), np.float32)
    yaw = np.zeros(2 * m)
    for i, k in enumerate(markers):
        c = np.asarray(k.centre, np.float64)
        n = np.array([float(k.normal[0]), float(k.normal[1]), 0.0])
        size = float(k.size)
        yaw[i] = yaw[m + i] = math.atan2(n[1], n[0])
        pos[i] = c + 0.003 * n
        pos[m + i] = c + 0.006 * n
        scale[i] = (0.004, size, size)
        scale[m + i] = (0.004, size * units.MARKER_BLACK_FRACTION, size * units.MARKER_BLACK_FRACTION)
    return codes, pos, yaw_quaternions(yaw), scale


def wall_marker_colours(codes: np.ndarray, highlighted: frozenset | set) -> np.ndarray:
    """(2M, 3) uint8 colours: borders white, or green for the codes in `highlighted`; bodies black."""
    m = len(codes)
    out = np.zeros((2 * m, 3), np.uint8)
    out[:m] = _rgb8(MARKER_BORDER)
    out[m:] = _rgb8(MARKER_BODY)
    for i, code in enumerate(codes.tolist()):
        if code in highlighted:
            out[i] = _rgb8(SEEN_COLOUR)
    return out
