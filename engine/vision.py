"""The camera model (SPEC section 4): which markers a robot's camera sees, and the numbers libkoki
would give for them.

World frame: metres, origin at the arena centre, +x east, +y north, +z up, headings in radians
anticlockwise from +x. Camera frame (as in the 2019 library): x right, y UP, z forward out of the lens.

Every candidate face (24 wall markers, then five faces per token) is handled at once with numpy.
Only elementwise arithmetic (exactly rounded: + - * / sqrt, min, max) reaches the results; sines,
cosines and arctangents go through libm (the math module) because numpy's SIMD versions of some of
them differ in the last bit between CPUs. So a capture is the same on every machine.

Face geometry: each face has nine points, the four corners of the marker with its white border
(used for the image bounds and occlusion tests), the four corners of its black body (the vertices
libkoki reports, and what the pixel-size test measures) and its centre. Corners are listed from
the principal (top-left) corner, then clockwise as seen from outside the face, which is also
clockwise as seen in the image of a camera the face points towards.

Token faces, in order: "top", "+x", "+y", "-x", "-y" (the token's local axes; heading 0 puts local
+x along world +x). The bottom face rests on the floor and is never seen. Wall markers have face
"wall".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from robocon.formats.units import (CAMERA_RESOLUTION, MARKER_BLACK_FRACTION, ORE, PI_CAMERA_FOCAL_LENGTHS,
                                   TEAMS, TOKEN_CODES, token_kind, token_owner)
from robocon.robot import vision as library
from robocon.robot.vision import (
    MARKER_ARENA,
    MARKER_TOKEN,
    TOKEN_FOOLS_GOLD,
    TOKEN_GOLD,
    TOKEN_NONE,
    TOKEN_ORE,
    MarkerInfo,
)

if TYPE_CHECKING:
    from robocon.engine.config import ArenaConfig, Camera

TOKEN_FACES = ("top", "+x", "+y", "-x", "-y")
WALL_FACE = "wall"

# Motion blur: a body counts as moving at or above these speeds (SPEC 4, condition 5).
BLUR_SPEED = 0.02  # m/s
BLUR_TURN = 0.05  # rad/s

# How the camera latency is split in `stats_times` (fractions of the total): a plausible split,
# not a measurement. The frame grab a quarter, the image conversion a tenth, libkoki's search the rest.
CAM_FRACTION = 0.25
MANIPULATION_FRACTION = 0.10

# The 2019 Pi camera's real focal lengths (fx, fy) in pixels per resolution: its optics, what
# decides the picture. The tables a robot program sees are its own copies (made from the same
# numbers), which only change what the library computes from the picture (see capture).
CAMERA_FOCAL_LENGTHS = MappingProxyType(PI_CAMERA_FOCAL_LENGTHS)

# The library's marker types (a robot's own copies of them are passed to capture).
LIBRARY_TYPES = (library.Marker, library.Point, library.ImageCoord, library.WorldCoord,
                 library.PolarCoord, library.Orientation)

_POINTS = 9  # per face: 4 border corners, 4 black-body corners, centre
_CENTRE = 8
_NEXT = np.array([5, 6, 7, 4])  # each black-body corner's clockwise neighbour
_AS_TAKEN = object()


class VisionScene(NamedTuple):
    """Everything about the arena that a capture needs and that does not move; built once per match.

    Faces are indexed 0..F-1: the wall markers first (in the order given), then token t's faces at
    ``n_walls + 5 * t + k`` for k indexing `TOKEN_FACES`. Bodies are robots 0..R-1 then tokens.
    """

    n_walls: int
    n_robots: int
    wall_x: np.ndarray  # (n_walls, 9) world x and y of the wall markers' points
    wall_y: np.ndarray
    wall_nx: np.ndarray  # (n_walls,) world x and y of their unit normals into the arena
    wall_ny: np.ndarray
    face_z: np.ndarray  # (F, 9) world z of every face's points (tokens never leave the floor)
    face_nz: np.ndarray  # (F,) world z of every face's normal
    token_local: np.ndarray  # (2, 5, 9) x and y of the token face points in the token's frame
    token_normal: np.ndarray  # (2, 5) x and y of the token face normals in the token's frame
    face_code: np.ndarray  # (F,) int marker code
    face_body: np.ndarray  # (F,) int body index, -1 for wall markers
    face_name: tuple  # (F,) str
    infos: tuple  # infos[zone][face] -> MarkerInfo, token_type relative to that zone
    face_width: tuple  # (F,) the real width of each face's black body, metres
    half: np.ndarray  # (3, B) box half extents per body: along heading, across, vertical
    radius: np.ndarray  # (B,) radius of each body's bounding sphere


class Capture(NamedTuple):
    """What one camera capture gives: the markers `see()` returns, and the log record."""

    markers: list
    record: dict


def camera_intrinsics(camera: Camera, res: tuple[int, int]) -> tuple[float, float]:
    """The camera's real focal lengths (fx, fy) in pixels: the Pi camera's, or with a config
    `fov` fx = fy = (W/2)/tan(fov/2)."""
    if camera.fov is not None:
        f = (res[0] / 2) / math.tan(math.radians(camera.fov) / 2)
        return (f, f)
    fx, fy = CAMERA_FOCAL_LENGTHS[tuple(res)]
    return (float(fx), float(fy))


def capture_latency(camera: Camera, res: tuple[int, int]) -> float:
    """Seconds a capture takes: the configured latency (at 640 px width) scaled by image width."""
    return camera.latency * res[0] / CAMERA_RESOLUTION[0]


def stats_times(camera: Camera, res: tuple[int, int]) -> dict:
    """The capture latency split into the 2019 library's timing stats (simulated seconds).

    "cam" is the frame grab, "manipulation" the image conversion, "find_markers" libkoki's
    search; they sum to `capture_latency` (see CAM_FRACTION and MANIPULATION_FRACTION).
    """
    total = capture_latency(camera, res)
    cam = total * CAM_FRACTION
    manipulation = total * MANIPULATION_FRACTION
    return {"cam": cam, "manipulation": manipulation, "find_markers": total - cam - manipulation}


def _square(centre, right, up, half_border: float, half_black: float) -> np.ndarray:
    """The 9 points (9, 3) of a square face: border corners, black corners (each top-left, top-right,
    bottom-right, bottom-left as seen from outside), then the centre."""
    c, r, u = (np.asarray(v, dtype=float) for v in (centre, right, up))
    signs = ((-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0))
    pts = [c + sr * h * r + su * h * u for h in (half_border, half_black) for sr, su in signs]
    pts.append(c)
    return np.array(pts)


def _token_type(code: int, zone: int) -> str:
    if token_kind(code) == ORE:
        return TOKEN_ORE
    return TOKEN_GOLD if token_owner(code) == zone else TOKEN_FOOLS_GOLD


def build_scene(
    arena: ArenaConfig,
    wall_markers,
    robot_sizes: Sequence[tuple[float, float, float]],
    token_codes: Sequence[int],
) -> VisionScene:
    """Precompute the static geometry: wall marker points, token face templates, marker infos per
    zone and the box of every body. ``robot_sizes`` is (length, width, height) per robot, in body
    order; tokens are bodies R..R+T-1 with codes ``token_codes``."""
    walls = []
    wall_normals = []
    for wm in wall_markers:
        nx, ny = wm.normal
        right = (-ny, nx, 0.0)  # to the right of someone facing the wall from inside the arena
        walls.append(_square(wm.centre, right, (0.0, 0.0, 1.0), wm.size / 2, wm.size * MARKER_BLACK_FRACTION / 2))
        wall_normals.append((nx, ny, 0.0))
    wall_pts = np.array(walls, dtype=float).reshape(len(walls), _POINTS, 3)

    s = arena.token_size
    hb, hk = arena.token_marker / 2, arena.token_marker * MARKER_BLACK_FRACTION / 2
    # (centre, normal, right, up) in the token frame, z measured from the floor. Side faces are
    # upright; the top face has its principal corner at local (-x, +y), then clockwise from above.
    faces = (
        ((0, 0, s), (0, 0, 1), (1, 0, 0), (0, 1, 0)),
        ((s / 2, 0, s / 2), (1, 0, 0), (0, 1, 0), (0, 0, 1)),
        ((0, s / 2, s / 2), (0, 1, 0), (-1, 0, 0), (0, 0, 1)),
        ((-s / 2, 0, s / 2), (-1, 0, 0), (0, -1, 0), (0, 0, 1)),
        ((0, -s / 2, s / 2), (0, -1, 0), (1, 0, 0), (0, 0, 1)),
    )
    token_local = np.array([_square(c, r, u, hb, hk) for c, _n, r, u in faces])  # (5, 9, 3)
    token_normal = np.array([n for _c, n, _r, _u in faces], dtype=float)  # (5, 3)

    codes = [wm.code for wm in wall_markers]
    bodies = [-1] * len(wall_markers)
    names = [WALL_FACE] * len(wall_markers)
    n_robots = len(robot_sizes)
    for t, code in enumerate(token_codes):
        codes += [code] * len(TOKEN_FACES)
        bodies += [n_robots + t] * len(TOKEN_FACES)
        names += list(TOKEN_FACES)

    wall_size = [wm.size * MARKER_BLACK_FRACTION for wm in wall_markers]
    token_size = arena.token_marker * MARKER_BLACK_FRACTION
    infos = []
    for zone in TEAMS:
        per_face = [MarkerInfo(c, MARKER_ARENA, TOKEN_NONE, c, sz) for c, sz in zip(codes, wall_size)]
        for code in token_codes:
            info = MarkerInfo(code, MARKER_TOKEN, _token_type(code, zone), code - TOKEN_CODES.start, token_size)
            per_face += [info] * len(TOKEN_FACES)
        infos.append(tuple(per_face))

    n_tokens = len(token_codes)
    wall_n = np.array(wall_normals, dtype=float).reshape(-1, 3)
    half = [(length / 2, width / 2, height / 2) for length, width, height in robot_sizes]
    half += [(s / 2, s / 2, s / 2)] * len(token_codes)
    return VisionScene(
        n_walls=len(wall_markers),
        n_robots=n_robots,
        wall_x=np.ascontiguousarray(wall_pts[:, :, 0]),
        wall_y=np.ascontiguousarray(wall_pts[:, :, 1]),
        wall_nx=wall_n[:, 0].copy(),
        wall_ny=wall_n[:, 1].copy(),
        face_z=np.concatenate((wall_pts[:, :, 2], np.tile(token_local[:, :, 2], (n_tokens, 1)))),
        face_nz=np.concatenate((wall_n[:, 2], np.tile(token_normal[:, 2], n_tokens))),
        token_local=np.ascontiguousarray(token_local[:, :, :2].transpose(2, 0, 1)),
        token_normal=np.ascontiguousarray(token_normal[:, :2].T),
        face_code=np.array(codes, dtype=np.int64),
        face_body=np.array(bodies, dtype=np.int64),
        face_name=tuple(names),
        infos=tuple(infos),
        face_width=tuple(wall_size + [token_size] * (len(TOKEN_FACES) * n_tokens)),
        half=np.array(half, dtype=float).reshape(-1, 3).T.copy(),
        radius=np.sqrt((np.array(half, dtype=float).reshape(-1, 3) ** 2).sum(axis=1)),
    )


def _camera_axes(pose, camera: Camera):
    """Camera position and its right, up and forward unit vectors in the world frame."""
    x, y, theta = (float(v) for v in pose)
    c, s = math.cos(theta), math.sin(theta)
    p = math.radians(camera.pitch)
    cp, sp = math.cos(p), math.sin(p)
    position = (x + camera.forward * c, y + camera.forward * s, camera.height)
    right = (s, -c, 0.0)
    up = (-c * sp, -s * sp, cp)
    forward = (c * cp, s * cp, sp)
    return position, right, up, forward


def _occlusion(scene: VisionScene, poses, cos_b, sin_b, cam, fx, fy, fz, own, viewer):
    """Which of the faces whose points are (fx, fy, fz), each (K, 9), are hidden from the
    camera at ``cam``: a segment from the camera to one of its corners passes through a body's box
    (slab test in the box's frame) other than ``own`` (K,) (the face's token, or -1) and the viewer.
    ``cos_b`` and ``sin_b`` are the cosine and sine of every body's heading.

    Boxes whose bounding sphere is further than the marker's radius from the segment to the face's
    centre cannot meet any corner segment, so only the remaining (face, box) pairs are tested.
    Returns (occluded (K,), nearest occluding body (K,), -1 where not occluded).
    """
    n_faces = fx.shape[0]
    bx, by = poses[:, 0], poses[:, 1]
    hx, hy, hz = scene.half[0], scene.half[1], scene.half[2]
    # Coarse cull: the centre segment against the box's bounding sphere inflated by the marker's radius.
    mx, my, mz = fx[:, _CENTRE] - cam[0], fy[:, _CENTRE] - cam[1], fz[:, _CENTRE] - cam[2]
    ex, ey, ez = fx[:, 0] - fx[:, _CENTRE], fy[:, 0] - fy[:, _CENTRE], fz[:, 0] - fz[:, _CENTRE]
    reach = np.sqrt(ex * ex + ey * ey + ez * ez)[:, None] + scene.radius
    wx, wy, wz = bx - cam[0], by - cam[1], hz - cam[2]
    wd = mx[:, None] * wx + my[:, None] * wy + mz[:, None] * wz
    dd = (mx * mx + my * my + mz * mz)[:, None]
    t = np.clip(wd / dd, 0.0, 1.0)
    gap2 = (wx * wx + wy * wy + wz * wz) - 2 * t * wd + t * t * dd
    near = gap2 < reach * reach
    near[:, viewer] = False
    rows = np.flatnonzero(own >= 0)
    near[rows, own[rows]] = False
    k, b = np.nonzero(near)
    occluded = np.zeros(n_faces, dtype=bool)
    occluder = np.full(n_faces, -1, dtype=np.int64)
    if k.size == 0:
        return occluded, occluder
    # Exact test: the four corner segments of each remaining pair, in the box's frame.
    cb, sb = cos_b[b][:, None], sin_b[b][:, None]
    ox, oy = (cam[0] - bx[b])[:, None], (cam[1] - by[b])[:, None]
    olx = ox * cb + oy * sb
    oly = oy * cb - ox * sb
    olz = cam[2] - hz[b][:, None]
    dx, dy, dz = fx[k, :4] - cam[0], fy[k, :4] - cam[1], fz[k, :4] - cam[2]
    dlx = dx * cb + dy * sb
    dly = dy * cb - dx * sb
    hbx, hby, hbz = hx[b][:, None], hy[b][:, None], hz[b][:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        ax, bx_ = (-hbx - olx) / dlx, (hbx - olx) / dlx
        ay, by_ = (-hby - oly) / dly, (hby - oly) / dly
        az, bz_ = (-hbz - olz) / dz, (hbz - olz) / dz
    # NaN (a segment lying in a box's boundary plane) propagates and counts as no hit: touching.
    enter = np.maximum(np.maximum(np.minimum(ax, bx_), np.minimum(ay, by_)), np.minimum(az, bz_))
    leave = np.minimum(np.minimum(np.maximum(ax, bx_), np.maximum(ay, by_)), np.maximum(az, bz_))
    hit = (enter < leave) & (leave > 1e-9) & (enter < 1.0 - 1e-9)
    # The nearest occluder of a face: least distance from the camera to where a segment enters it.
    length = np.sqrt(dx * dx + dy * dy + dz * dz)
    dist = np.where(hit, np.maximum(enter, 0.0) * length, np.inf).min(axis=1)
    dense = np.full(near.shape, np.inf)
    dense[k, b] = dist
    nearest = np.argmin(dense, axis=1)
    occluded = np.isfinite(dense[np.arange(n_faces), nearest])
    occluder = np.where(occluded, nearest, -1)
    return occluded, occluder


def _mean4(a):
    """Row means of a (K, 4) array, added left to right as libkoki does."""
    return (a[:, 0] + a[:, 1] + a[:, 2] + a[:, 3]) / 4


def _moving(v) -> np.ndarray:
    return (v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] >= BLUR_SPEED * BLUR_SPEED) | (np.abs(v[:, 2]) >= BLUR_TURN)


def _orientation(ax, ay, az, bx, by, bz):
    """libkoki's rotation estimate (src/rotation.c) of one marker, in degrees (rot_x, rot_y, rot_z).

    ``a`` and ``b`` are its first two black-body corners relative to their centre, camera frame,
    listed from the principal corner clockwise as seen in the image. libkoki starts from the
    corner that appears top-left and adds the quarter turns by which the principal corner is
    turned from there (its rotation offset); starting from the principal corner itself gives the
    same sum, because a square's consecutive corners all give the same normal and their top-edge
    angles differ by exactly those quarter turns.
    """
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
    nx, ny, nz = nx / norm, ny / norm, nz / norm
    rx = math.asin(max(-1.0, min(1.0, ny)))
    ry = math.pi - math.atan2(nx, nz)
    if ry >= math.pi:
        ry -= 2 * math.pi
    ry = -ry
    # Un-rotate the top edge's midpoint about x and then y; its angle from "up" is the z rotation.
    sx, sy, cx, cy = math.sin(-rx), math.sin(-ry), math.cos(-rx), math.cos(-ry)
    mx, my, mz = (ax + bx) / 2, (ay + by) / 2, (az + bz) / 2
    ux = cy * mx + sy * mz
    uy = sx * sy * mx + cx * my - sx * cy * mz
    rz = -math.degrees(math.atan2(ux, uy))
    if rz <= -180.0:
        rz += 360.0
    return math.degrees(rx) + 0.0, math.degrees(ry) + 0.0, rz + 0.0  # + 0.0 turns -0.0 into 0.0


def koki_pose(points, focal, width):
    """libkoki's pose estimate (src/pose.c, after Hung et al. 1985) of one marker: the camera-frame
    positions (x right, y up, z forward) of its four black-body corners, from their image points
    ``points`` ((x, y) pixels from the principal point, y up; clockwise from the corner that
    appears top-left, as libkoki lists them), the focal length it is told and the marker width
    it is told. The result scales with both: told twice the width, every length doubles.

    The rays through the image points meet the corners at k0..k3 times their length; the
    corners of a parallelogram satisfy P3 = P1 + P2 - P0, three linear equations in k0/k3,
    k1/k3 and k2/k3 (solved here by Cramer's rule); the side P0-P3 being `width` fixes k3.
    Returns None where the equations have no solution (libkoki would not find such a quad).
    """
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = points
    f = focal
    # Columns of A: (-x0, -y0, -f), (x1, y1, f), (x2, y2, f); right-hand side (x3, y3, f).
    c12 = (y1 * f - f * y2, f * x2 - x1 * f, x1 * y2 - y1 * x2)                # c1 x c2
    det = -x0 * c12[0] - y0 * c12[1] - f * c12[2]
    if det == 0.0:
        return None
    k0 = (x3 * c12[0] + y3 * c12[1] + f * c12[2]) / det
    cb2 = (y3 * f - f * y2, f * x2 - x3 * f, x3 * y2 - y3 * x2)                # b x c2
    k1 = (-x0 * cb2[0] - y0 * cb2[1] - f * cb2[2]) / det
    c1b = (y1 * f - f * y3, f * x3 - x1 * f, x1 * y3 - y1 * x3)                # c1 x b
    k2 = (-x0 * c1b[0] - y0 * c1b[1] - f * c1b[2]) / det
    ex, ey, ez = -k0 * x0 - x3, -k0 * y0 - y3, -k0 * f - f
    side = math.sqrt(ex * ex + ey * ey + ez * ez)
    if not side > 0.0:
        return None
    k3 = abs(width / side)
    ks = (abs(k0) * k3, abs(k1) * k3, abs(k2) * k3, k3)
    corners = [(x * k, y * k, f * k) for (x, y), k in zip(points, ks)]
    if not all(math.isfinite(c) for corner in corners for c in corner):
        return None
    return corners


def capture(
    scene: VisionScene,
    poses: np.ndarray,
    velocities: np.ndarray,
    viewer: int,
    camera: Camera,
    res: tuple[int, int],
    zone: int,
    timestamp: float,
    rng: np.random.Generator,
    *,
    focal: float | None = None,
    lut: dict | None = None,
    types: tuple | None = None,
    reported_res=_AS_TAKEN,
) -> Capture:
    """One capture by robot ``viewer`` (body index) of zone ``zone`` with every body at ``poses``
    (n, 3: x, y, theta) moving at ``velocities`` (n, 3: vx, vy, omega), at resolution ``res``.

    The picture comes from the camera's real optics (`camera_intrinsics`); the numbers reported
    are what the 2019 library made of it (SPEC 4): each seen marker's corners wobble by
    `camera.corner_noise` pixels, then libkoki's pose estimate (`koki_pose`) turns them into
    camera-frame positions with the focal length the library told it (``focal``; by default
    the mean of the real fx and fy) and the marker width `camera.assumed_marker_width`
    ("true": each marker's real width). Markers come in libkoki's raster-scan order: by the
    image row of their top-most corner, then its column.

    The robot's library decides the rest: ``lut`` (code -> MarkerInfo, its table for the
    robot's zone; markers it does not list are left out; default: the arena's codes, token types
    relative to ``zone``), ``types`` (its Marker, Point, ImageCoord, WorldCoord, PolarCoord,
    Orientation; default the shared module's) and ``reported_res`` (what `marker.res` says).

    Draws one pixel-noise value per face (F values, in face order) from ``rng`` per call, then
    (with corner noise) eight normal values per face, u then v of its four corners. Returns the markers and a JSON-ready record of
    the camera, the markers seen (with the distance reported and the true world position of
    each) and every marker facing the camera within the field of view that was rejected, with
    the first failed reason of: outside image, occluded, too small, blurred.
    """
    res = tuple(res)
    assert res in CAMERA_FOCAL_LENGTHS, f"resolution {res} is not one of the camera's"
    width, height = res
    fx, fy = camera_intrinsics(camera, res)
    if focal is None:
        focal = (fx + fy) / 2
    poses = np.asarray(poses, dtype=float)
    nw, nr = scene.n_walls, scene.n_robots
    cam, right, up, fwd = _camera_axes(poses[viewer], camera)

    # Every face's nine points and normal in the world frame.
    tok = poses[nr:]
    # Trigonometry through libm (math), not numpy, whose SIMD versions differ between CPUs.
    headings = poses[:, 2].tolist()
    cos_b = np.array([math.cos(t) for t in headings])
    sin_b = np.array([math.sin(t) for t in headings])
    c = cos_b[nr:, None, None]
    s = sin_b[nr:, None, None]
    lx, ly = scene.token_local
    Z, NZ = scene.face_z, scene.face_nz
    n_faces = Z.shape[0]
    X = np.empty((n_faces, _POINTS))
    Y = np.empty((n_faces, _POINTS))
    X[:nw], Y[:nw] = scene.wall_x, scene.wall_y
    X[nw:] = (tok[:, 0, None, None] + c * lx - s * ly).reshape(-1, _POINTS)
    Y[nw:] = (tok[:, 1, None, None] + s * lx + c * ly).reshape(-1, _POINTS)
    c, s = c[:, :, 0], s[:, :, 0]
    tnx, tny = scene.token_normal
    NX = np.concatenate((scene.wall_nx, (c * tnx - s * tny).ravel()))
    NY = np.concatenate((scene.wall_ny, (s * tnx + c * tny).ravel()))

    noise = rng.uniform(-camera.pixel_noise / 2, camera.pixel_noise / 2, size=n_faces)

    # (1) facing the camera.
    facing = (cam[0] - X[:, _CENTRE]) * NX + (cam[1] - Y[:, _CENTRE]) * NY + (cam[2] - Z[:, _CENTRE]) * NZ > 0
    # Camera frame coordinates and the pinhole projection of every point.
    DX, DY, DZ = X - cam[0], Y - cam[1], Z - cam[2]
    CX = DX * right[0] + DY * right[1]
    CY = DX * up[0] + DY * up[1] + DZ * up[2]
    CZ = DX * fwd[0] + DY * fwd[1] + DZ * fwd[2]
    front = CZ > 1e-9
    inv = 1.0 / np.where(front, CZ, 1.0)
    U = width / 2 + fx * CX * inv
    V = height / 2 - fy * CY * inv
    inside = front & (U >= 0) & (U <= width) & (V >= 0) & (V <= height)
    # (2) whole marker in the image; a face is listed at all if any border corner or its centre is.
    border_in = inside[:, :4]
    listed = facing & (border_in.any(axis=1) | inside[:, _CENTRE])
    whole = facing & border_in.all(axis=1)

    # (3) occlusion, for the faces wholly in the image.
    cand = np.flatnonzero(whole)
    occluded = np.zeros(n_faces, dtype=bool)
    occluder = np.full(n_faces, -1, dtype=np.int64)
    if cand.size:
        own = scene.face_body[cand]
        occluded[cand], occluder[cand] = _occlusion(
            scene, poses, cos_b, sin_b, cam, X[cand], Y[cand], Z[cand], own, viewer
        )

    # (4) the black body's shortest side in pixels.
    du = U[:, 4:8] - U[:, _NEXT]
    dv = V[:, 4:8] - V[:, _NEXT]
    side = np.sqrt(du * du + dv * dv)
    pixels = np.minimum(np.minimum(side[:, 0], side[:, 1]), np.minimum(side[:, 2], side[:, 3]))
    small = pixels < camera.min_pixels + noise

    # (5) motion blur.
    blurred = np.zeros(n_faces, dtype=bool)
    if camera.motion_blur:
        moving = _moving(np.asarray(velocities, dtype=float))
        if moving[viewer]:
            blurred[:] = True
        else:
            tb = scene.face_body[nw:]
            blurred[nw:] = moving[tb]

    seen = whole & ~occluded & ~small & ~blurred
    seen_idx = np.flatnonzero(seen)
    rejected_idx = np.flatnonzero(listed & ~seen)

    # What the library reports for each marker seen: libkoki's numbers from the picture.
    infos = scene.infos[zone]
    codes = scene.face_code.tolist()
    bodies = scene.face_body.tolist()
    names = scene.face_name
    widths = scene.face_width
    assumed = camera.assumed_marker_width
    Marker, Point, ImageCoord, WorldCoord, PolarCoord, Orientation = types or LIBRARY_TYPES
    zero_polar = PolarCoord(0, 0, 0)
    if reported_res is _AS_TAKEN:
        reported_res = res
    fl = seen_idx.tolist()
    us, vs = U[seen_idx, 4:8], V[seen_idx, 4:8]
    if camera.corner_noise > 0:
        # Every corner's image position wobbles (seeded), before anything is computed from it.
        # Drawn for every face, so that a face's wobble never depends on what else is seen.
        wobble = rng.standard_normal((n_faces, 2, 4))[seen_idx] * camera.corner_noise
        us, vs = us + wobble[:, 0], vs + wobble[:, 1]
    # Marker centres in the world frame, for the viewer's beams; the log rounds to 0.1 mm / 0.01 px.
    listed_idx = np.flatnonzero(listed)
    centres = np.round(np.stack([X[listed_idx, _CENTRE], Y[listed_idx, _CENTRE], Z[listed_idx, _CENTRE]], axis=1), 4)
    world_of = dict(zip(listed_idx.tolist(), centres.tolist()))
    cx, cy = width / 2, height / 2
    found = []
    for f, uk, vk in zip(fl, us.tolist(), vs.tolist()):
        info = infos[f] if lut is None else lut.get(codes[f])
        if info is None:
            continue    # a code the library's table does not list: it ignored those
        # libkoki lists the corners from the one that appears top-left; ours start at the principal.
        first = min(range(4), key=lambda i: (uk[i] + vk[i], i))
        order = [(first + j) % 4 for j in range(4)]
        pose = koki_pose([(uk[i] - cx, cy - vk[i]) for i in order], focal,
                         widths[f] if assumed == "true" else assumed)
        if pose is None:
            continue
        corners = [None] * 4
        for j, i in enumerate(order):
            corners[i] = pose[j]
        mx = (corners[0][0] + corners[1][0] + corners[2][0] + corners[3][0]) / 4
        my = (corners[0][1] + corners[1][1] + corners[2][1] + corners[3][1]) / 4
        mz = (corners[0][2] + corners[1][2] + corners[2][2] + corners[3][2]) / 4
        length = math.sqrt(mx * mx + my * my + mz * mz)
        rot_x = math.degrees(math.asin(max(-1.0, min(1.0, my / length)))) + 0.0
        rot_y = math.degrees(math.atan2(mx, mz)) + 0.0
        (ax, ay, az), (bx, by, bz) = corners[0], corners[1]
        rotation = _orientation(ax - mx, ay - my, az - mz, bx - mx, by - my, bz - mz)
        vertices = [Point(ImageCoord(uk[i], vk[i]), WorldCoord(*corners[i]), zero_polar) for i in range(4)]
        centre = Point(ImageCoord(sum(uk) / 4, sum(vk) / 4), WorldCoord(mx, my, mz),
                       PolarCoord(length, rot_x, rot_y))
        marker = Marker(info, timestamp, reported_res, vertices, centre, Orientation(*rotation))
        # libkoki's raster scan meets a marker at its top-most corner: top rows first, then left.
        top = min(range(4), key=lambda i: (vk[i], uk[i]))
        record = {
            "code": codes[f],
            "body": None if bodies[f] < 0 else bodies[f],
            "face": names[f],
            "dist": round(length, 6),
            "rot_y": round(rot_y, 4),
            "corners_px": [[round(uk[i], 2), round(vk[i], 2)] for i in range(4)],
            "world": world_of[f],
        }
        found.append(((vk[top], uk[top], f), marker, record))
    found.sort(key=lambda item: item[0])
    markers = [marker for _, marker, _ in found]
    seen_rec = [record for _, _, record in found]

    rejected = []
    occl, whl, sml, pxs = occluded.tolist(), whole.tolist(), small.tolist(), pixels.tolist()
    occ_by = occluder.tolist()
    for f in rejected_idx.tolist():
        entry = {"code": codes[f], "body": None if bodies[f] < 0 else bodies[f], "face": names[f],
                 "world": world_of[f]}
        if not whl[f]:
            entry["reason"] = "outside image"
        elif occl[f]:
            entry["reason"] = "occluded"
            entry["by"] = occ_by[f]
        elif sml[f]:
            entry["reason"] = "too small"
            entry["pixels"] = round(pxs[f], 2)
        else:
            entry["reason"] = "blurred"
        rejected.append(entry)

    record = {
        "camera": {
            "position": [float(v) for v in cam],
            "heading": float(poses[viewer, 2]),
            "pitch": float(camera.pitch),
            "fx": fx,
            "fy": fy,
            "width": int(width),
            "height": int(height),
        },
        "seen": seen_rec,
        "rejected": rejected,
    }
    return Capture(markers, record)
