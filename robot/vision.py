"""The 2019 library's vision module: marker types, the camera tables and `Vision.see()`.

Names, values and tuple shapes are the library's (systemetric/robot, 2019); programs unpack
these tuples by position, so the field order is part of the API. The focal-length tables are
what the library told libkoki to compute distances with: a program may edit them (the 2019
docs told USB-camera users to), which changes the distances it is told, not what the camera
sees. The picture itself is taken by the simulator (see robocon.engine.vision).
"""

import functools
import os
import threading
import time
from collections import namedtuple

from robocon.formats.units import CAMERA_RESOLUTION as _OPENED_AT
from robocon.formats.units import MARKER_BLACK_FRACTION as _BLACK, PI_CAMERA_FOCAL_LENGTHS as _PI_TABLE

from ._engine import context as _context

picamera_focal_lengths = dict(_PI_TABLE)  # fx, fy tuples

# For now we are assuming that the USB camera is exactly like the Pi Cam
usbcamera_focal_lengths = dict(_PI_TABLE)

# Source: <https://elinux.org/Rpi_Camera_Module#Technical_Parameters_.28v.2_board.29>
FOCAL_LENGTH_MM = 4.0
SENSOR_WIDTH_MM = 3.674
SENSOR_HEIGHT_MM = 2.760

MARKER_ARENA, MARKER_TOKEN, MARKER_BUCKET_SIDE, MARKER_BUCKET_END = 'arena', 'token', 'bucket-side', 'bucket-end'
TOKEN_NONE, TOKEN_ORE, TOKEN_FOOLS_GOLD, TOKEN_GOLD = 'none', 'ore', 'fools-gold', 'gold'

marker_offsets = {
    MARKER_ARENA: 0,
    MARKER_TOKEN: 32,
    MARKER_BUCKET_SIDE: 72,
    MARKER_BUCKET_END: 76,
}

# The numbers here (e.g. `0.25`) are in metres -- the 10/12 is a scaling factor
# so that libkoki gets the size of the 10x10 black/white portion (not including
# the white border), but so that humans can measure sizes including the border.
marker_sizes = {
    MARKER_ARENA: 0.25 * _BLACK,
    MARKER_TOKEN: 0.1 * _BLACK,
    MARKER_BUCKET_SIDE: 0.1 * _BLACK,
    MARKER_BUCKET_END: 0.1 * _BLACK,
}

MarkerInfo = namedtuple("MarkerInfo", "code marker_type token_type offset size")
ImageCoord = namedtuple("ImageCoord", "x y")
WorldCoord = namedtuple("WorldCoord", "x y z")
PolarCoord = namedtuple("PolarCoord", "length rot_x rot_y")
Orientation = namedtuple("Orientation", "rot_x rot_y rot_z")
Point = namedtuple("Point", "image world polar")

# Number of markers per group
marker_group_counts = {
    "dev": [(MARKER_ARENA, 24),
            (MARKER_TOKEN, 40),
            (MARKER_BUCKET_SIDE, 4),
            (MARKER_BUCKET_END, 4)],
    "comp": [(MARKER_ARENA, 24),
             (MARKER_TOKEN, 40),
             (MARKER_BUCKET_SIDE, 4),
             (MARKER_BUCKET_END, 4)],
}


def create_marker_lut(counts, zone):
    """code -> MarkerInfo for one zone; token types are relative to that zone's team."""
    lut = {}
    for marker_type, num_markers in counts:
        for n in range(0, num_markers):
            token_type = TOKEN_NONE
            if marker_type == MARKER_TOKEN:
                if n < 10:
                    token_type = TOKEN_ORE
                else:
                    token_n = n - 10
                    if int(token_n / 3) == zone:
                        token_type = TOKEN_GOLD
                    else:
                        token_type = TOKEN_FOOLS_GOLD

            code = marker_offsets[marker_type] + n
            m = MarkerInfo(code=code,
                           marker_type=marker_type,
                           token_type=token_type,
                           offset=n,
                           size=marker_sizes[marker_type])
            lut[code] = m
    return lut


# marker_luts[mode][arena][zone][code] -> MarkerInfo
marker_luts = {
    mode: {arena: [create_marker_lut(marker_group_counts[mode], zone) for zone in range(4)]
           for arena in ("A", "B")}
    for mode in ("dev", "comp")
}

MarkerBase = namedtuple("Marker", "info timestamp res vertices centre orientation")


class Marker(MarkerBase):
    """A seen marker; `dist` and `rot_y` are shortcuts for centre.polar.length and .rot_y."""

    # noinspection PyUnusedLocal,PyMissingConstructor
    def __init__(self, *a, **kwd):
        # Aliases
        self.dist = self.centre.polar.length
        self.rot_y = self.centre.polar.rot_y


class Timer(object):
    def __enter__(self):
        self.start = time.time()

    def __exit__(self, t, v, tb):
        self.time = time.time() - self.start
        return False


# The types the simulator builds this module's markers with (each robot has its own module).
_MARKER_TYPES = (Marker, Point, ImageCoord, WorldCoord, PolarCoord, Orientation)

# _OPENED_AT: the camera's resolution when the library opened it; the Pi camera branch of the
# 2019 library raised UnboundLocalError on any other (see Vision.see).


class Vision(object):
    """The camera and libkoki: `see()` takes a picture and returns the markers in it."""

    def __init__(self, camera_device, lib=None, res=_OPENED_AT):
        # camera_device None is the Pi camera; a device path is a USB camera.
        self._camera_device = camera_device
        self._res = res
        self._ctx = _context()
        self.lock = threading.Lock()

    def see(self, mode, arena, res=None, stats=False, save=True, fast_capture=True, zone=0):
        """The markers in a picture taken now, in the order libkoki finds them; with stats=True,
        (markers, times) with the simulated seconds each stage took. `res=None` keeps the
        camera's resolution (and the markers' `res` reads None, as in the library)."""
        usb = self._camera_device is not None
        table = usbcamera_focal_lengths if usb else picamera_focal_lengths
        if res is not None and res not in table:
            raise ValueError("Invalid resolution: {}".format(res))
        lut = marker_luts[mode][arena][zone]
        shot = self._res if res is None else res
        if not usb and shot != _OPENED_AT:
            self._ctx.warn_once(
                "resolution",
                "see(res={}): the 2019 robot's library raised UnboundLocalError at any resolution "
                "but {} and every later see() hung; robocon takes the picture anyway".format(res, _OPENED_AT))
        # What the library handed libkoki: the focal lengths of its own table, averaged (pose.c).
        fx, fy = table[shot]
        focal = (float(fx) + float(fy)) / 2
        markers, times = self._ctx.see(shot, focal=focal, lut=lut, types=_MARKER_TYPES, reported_res=res)
        if stats:
            return markers, times
        return markers
