"""Marker types and camera tables, named and shaped exactly as in the 2019 robot library.

Programs unpack these tuples by position, so the field order is part of the API.
"""

from collections import namedtuple

from robocon.formats.units import MARKER_BLACK_FRACTION as _BLACK, PI_CAMERA_FOCAL_LENGTHS as _PI_TABLE

MARKER_ARENA, MARKER_TOKEN = "arena", "token"
TOKEN_NONE, TOKEN_ORE, TOKEN_FOOLS_GOLD, TOKEN_GOLD = "none", "ore", "fools-gold", "gold"

# Focal lengths (fx, fy) in pixels of the 2019 Raspberry Pi camera, per resolution.
picamera_focal_lengths = dict(_PI_TABLE)

# The 2019 library assumed a USB camera behaves like the Pi camera, and so do we.
usbcamera_focal_lengths = dict(picamera_focal_lengths)

# Marker sizes are of the black body only: 10/12 of the side with its white border.
marker_sizes = {
    MARKER_ARENA: 0.25 * _BLACK,
    MARKER_TOKEN: 0.1 * _BLACK,
}

MarkerInfo = namedtuple("MarkerInfo", "code marker_type token_type offset size")
ImageCoord = namedtuple("ImageCoord", "x y")
WorldCoord = namedtuple("WorldCoord", "x y z")
PolarCoord = namedtuple("PolarCoord", "length rot_x rot_y")
Orientation = namedtuple("Orientation", "rot_x rot_y rot_z")
Point = namedtuple("Point", "image world polar")

MarkerBase = namedtuple("Marker", "info timestamp res vertices centre orientation")


class Marker(MarkerBase):
    """A seen marker; `dist` and `rot_y` are shortcuts for centre.polar.length and .rot_y."""

    def __init__(self, *args, **kwargs):
        self.dist = self.centre.polar.length
        self.rot_y = self.centre.polar.rot_y
