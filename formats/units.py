"""The units and game constants every layer shares, each spelled once (SPEC 2 and 6).

Times are integer nanoseconds of match time (`NS` to the second); lengths are metres. Zone index
and team number are the same thing: zone 0 is team 0's. Imports nothing.
"""

from __future__ import annotations

# -- time ------------------------------------------------------------------------------------------

NS = 1_000_000_000                   # nanoseconds per second
STEPS_PER_SECOND = 64                # physics steps per simulated second
STEP_NS = NS // STEPS_PER_SECOND     # one physics step: 15,625,000 ns exactly
STEP = 1 / STEPS_PER_SECOND          # one physics step in seconds (pymunk's dt)
# time.time() at the start of every match: 2019-03-16 10:00:00 UTC, the Gold Rush competition.
EPOCH_NS = 1_552_730_400 * NS

# -- teams -----------------------------------------------------------------------------------------

TEAMS = (0, 1, 2, 3)                 # == zones: 0 west, 1 north, 2 east, 3 south
TEAM_NAMES = {0: "yellow", 1: "green", 2: "red", 3: "blue"}
TEAM_COLOURS = {                     # (r, g, b) in 0..1
    0: (1.0, 0.84, 0.0),
    1: (0.1, 0.65, 0.2),
    2: (0.85, 0.1, 0.1),
    3: (0.1, 0.3, 0.9),
}
NO_TEAM_COLOUR = (0.5, 0.5, 0.5)

# -- tokens ----------------------------------------------------------------------------------------

ORE_CODES = range(32, 42)            # the standard layout uses 32-40
GOLD_CODES = range(42, 54)           # three per team, team 0's first
TOKEN_CODES = range(ORE_CODES.start, GOLD_CODES.stop)
GOLD_PER_TEAM = 3
ORE_COLOUR = (0.55, 0.55, 0.58)
GOLD_COLOUR = (0.95, 0.72, 0.15)
ORE, GOLD = "ore", "gold"            # token_kind's words
TOKEN_CODES_TEXT = (f"{ORE} {ORE_CODES.start}-{ORE_CODES.stop - 1}, "
                    f"{GOLD} {GOLD_CODES.start}-{GOLD_CODES.stop - 1}")


def token_kind(code: int) -> str:
    """"ore" or "gold" for a token's marker code; ValueError for a code that is not a token's."""
    if code in ORE_CODES:
        return ORE
    if code in GOLD_CODES:
        return GOLD
    raise ValueError(f"not a token code: {code!r} (token codes are {TOKEN_CODES_TEXT})")


def token_owner(code: int) -> int | None:
    """The team owning gold token `code` ((code - 42) // 3), None for ore; ValueError for
    a code that is not a token's."""
    if token_kind(code) == ORE:
        return None
    return (code - GOLD_CODES.start) // GOLD_PER_TEAM


def token_name(code: int) -> str:
    """What a token is, in words: "ore", or "gold of team 1" (a code no gold has reads as ore)."""
    return f"{GOLD} of team {token_owner(code)}" if code in GOLD_CODES else ORE


def team_name(team: int) -> str:
    """A team as every part of robocon names it: its number and its colour, "2 red"."""
    return f"{team} {TEAM_NAMES[team]}" if team in TEAM_NAMES else str(team)


def team_colour(team: int) -> tuple[float, float, float]:
    """A team's colour; grey for anything that is not a team."""
    return TEAM_COLOURS.get(team, NO_TEAM_COLOUR)


def token_colour(code: int) -> tuple[float, float, float]:
    """A token's body colour: ore grey, gold gold."""
    return GOLD_COLOUR if code in GOLD_CODES else ORE_COLOUR

# -- matches ---------------------------------------------------------------------------------------

MATCH_SECONDS = 180.0                # a match's length unless its file says otherwise
MAX_MATCH_SECONDS = 3600.0           # the longest match a config may ask for

# -- what a robot may print (SPEC 6): past either cap, lines are counted, not kept ------------------
# The engine's caps (engine/scheduler.py) as the reader budgets a file by them; a test keeps the two equal.

PRINT_LINE_CHARS = 10_000            # characters of a printed line kept in one log line
PRINT_LINE_CAP = 1_000_000           # lines kept per robot
PRINT_BYTE_CAP = 50_000_000          # bytes (UTF-8) kept per robot
# Events (motor, servo, GPIO writes, warnings) recorded per robot per simulated second; past it they
# are counted and one events_dropped event says how many (a motor-flipping loop writes 50,000 a second).
EVENT_CAP = 1_000

# -- the camera and the markers (SPEC 4) ----------------------------------------------------------

CAMERA_RESOLUTION = (640, 480)       # see()'s default; the camera's latency is configured at its width
# Focal lengths (fx, fy) in pixels of the 2019 Raspberry Pi camera, per resolution.
PI_CAMERA_FOCAL_LENGTHS = {
    (1920, 1440): (1393, 1395),
    (1920, 1088): (2431, 2431),
    (1296, 976): (955, 955),
    (1296, 736): (962, 962),
    (640, 480): (463, 463),
}
MARKER_BLACK_FRACTION = 10 / 12      # a marker's black body: 10/12 of its side with the white border
