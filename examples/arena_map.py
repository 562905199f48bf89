"""Where things are in the Gold Rush arena, as numbers a robot program can use.

The arena is a 6 m square. We put the origin at its centre, x towards the east wall (zone 2),
y towards the north wall (zone 1). Headings are in degrees, anticlockwise from east (0 = east,
90 = north), the usual maths convention, so that cos and sin work as at school.

Each zone is a 2 m x 0.5 m strip in the middle of one wall. It is often easier to think about a
zone in its own coordinates: `depth` (metres from the zone's wall into the arena) and `along`
(metres along the wall, positive to your left when you stand in the zone looking into the arena).
"""

import math

ARENA_HALF = 3.0      # metres from the centre to each wall
ZONE_WIDTH = 2.0      # along the wall
ZONE_DEPTH = 0.5      # into the arena
TOKEN_SIZE = 0.11     # tokens are 11 cm cubes

# The heading that points from each zone's wall straight into the arena.
# Zone 0 is on the west wall, 1 north, 2 east, 3 south.
INTO_ARENA = {0: 0.0, 1: -90.0, 2: 180.0, 3: 90.0}

MARKERS_PER_WALL = 6


def direction(heading):
    """The unit vector (dx, dy) pointing along `heading` (degrees)."""
    return math.cos(math.radians(heading)), math.sin(math.radians(heading))


def wall_marker(code):
    """Position (x, y) of arena marker `code` (0-23) and the heading its face points along.

    Markers are 1 m apart, starting 0.5 m from a corner. Codes 0-5 run north along the west wall
    (zone 0's wall), 6-11 east along the north wall, 12-17 south along the east wall and 18-23
    west along the south wall. So wall w carries codes 6w..6w+5 and faces INTO_ARENA[w].
    """
    wall, i = divmod(code, MARKERS_PER_WALL)
    along = -2.5 + i   # metres from the wall's middle, in the direction the codes run
    if wall == 0:
        return (-ARENA_HALF, along), INTO_ARENA[0]
    if wall == 1:
        return (along, ARENA_HALF), INTO_ARENA[1]
    if wall == 2:
        return (ARENA_HALF, -along), INTO_ARENA[2]
    return (-along, -ARENA_HALF), INTO_ARENA[3]


def zone_point(zone, depth, along):
    """World (x, y) of the point `depth` metres into the arena from the middle of `zone`'s wall
    and `along` metres to the left (looking into the arena)."""
    ix, iy = direction(INTO_ARENA[zone])
    left_x, left_y = -iy, ix
    x = -ARENA_HALF * ix + depth * ix + along * left_x
    y = -ARENA_HALF * iy + depth * iy + along * left_y
    return x, y


def zone_coords(zone, x, y):
    """The inverse of zone_point: (depth, along) of the world point (x, y) for `zone`."""
    ix, iy = direction(INTO_ARENA[zone])
    depth = ARENA_HALF + x * ix + y * iy
    along = -x * iy + y * ix
    return depth, along


def token_in_zone(zone, x, y):
    """True if a token centred on (x, y) lies fully inside `zone` (that is when it scores)."""
    depth, along = zone_coords(zone, x, y)
    half = TOKEN_SIZE / 2
    return depth <= ZONE_DEPTH - half and abs(along) <= ZONE_WIDTH / 2 - half


def in_any_zone(x, y):
    """The zone whose strip contains the point (x, y), or None."""
    for zone in range(4):
        depth, along = zone_coords(zone, x, y)
        if depth <= ZONE_DEPTH and abs(along) <= ZONE_WIDTH / 2:
            return zone
    return None


def inside_arena(x, y, margin=0.0):
    """True if (x, y) is at least `margin` metres from every wall."""
    return abs(x) <= ARENA_HALF - margin and abs(y) <= ARENA_HALF - margin
