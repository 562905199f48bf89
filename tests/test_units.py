"""The shared units and game rules of robocon.formats.units, against SPEC 2 and 6."""

import pytest

from robocon.formats.units import (
    EPOCH_NS, NS, STEP, STEP_NS, STEPS_PER_SECOND, TEAM_NAMES, TEAMS, token_kind, token_name, token_owner)


def test_time_units():
    assert NS == 10**9 and STEPS_PER_SECOND == 64
    assert STEP_NS == 15_625_000 and STEP == 1 / 64 and STEP_NS * STEPS_PER_SECOND == NS
    # time.time() at the start of a match: 2019-03-16 10:00:00 UTC.
    assert EPOCH_NS == 1_552_730_400 * 10**9


def test_teams():
    assert TEAMS == (0, 1, 2, 3)
    assert [TEAM_NAMES[t] for t in TEAMS] == ["yellow", "green", "red", "blue"]


def test_token_kind_and_owner():
    assert [token_kind(c) for c in (32, 40, 41)] == ["ore"] * 3
    assert [token_kind(c) for c in (42, 47, 53)] == ["gold"] * 3
    assert [token_owner(c) for c in (32, 41)] == [None, None]
    assert [token_owner(c) for c in range(42, 54)] == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3]
    assert [token_owner(c) for c in (42, 44, 45, 47, 48, 50, 51, 53)] == [0, 0, 1, 1, 2, 2, 3, 3]


def test_token_names():
    # How the viewer and the match's words name a token: gold by its owner (code 47: (47 - 42) // 3).
    assert [token_name(c) for c in (32, 41, 42, 47, 53)] == ["ore", "ore", "gold of team 0", "gold of team 1",
                                                             "gold of team 3"]
    assert token_name(99) == "ore"   # a code a damaged file may hold: no owner


@pytest.mark.parametrize("code", [0, 23, 31, 54, 100])
def test_non_token_codes_are_refused(code):
    with pytest.raises(ValueError, match="not a token code"):
        token_kind(code)
    with pytest.raises(ValueError, match="ore 32-41, gold 42-53"):
        token_owner(code)
