"""formats.diff: two match files compared record by record, without the engine."""

from robocon.formats.diff import compare, second_of

HELLO = "import robot, time\nR = robot.Robot()\ntime.sleep(1.5)\nprint({!r})\n"


def test_the_same_match_has_no_differences(simulate):
    a, _ = simulate({"bot.py": HELLO.format("hi")}, duration=2)
    b, _ = simulate({"bot.py": HELLO.format("hi")}, duration=2)
    assert compare(a, b) == []


def test_a_different_print_is_named_with_its_time(simulate):
    a, _ = simulate({"bot.py": HELLO.format("hi")}, duration=2)
    b, _ = simulate({"bot.py": HELLO.format("ho")}, duration=2)
    diffs = compare(a, b)
    # the sources differ (untimed), then robot 0's one line, printed at 1.5 s + costs: second 2
    assert diffs[0].t_ns is None and diffs[0].text.startswith("source bot.py differs at line 4")
    [line] = [d for d in diffs if "output" in d.text]
    assert second_of(line.t_ns) == 2
    assert line.text == "robot 0's output differs at line 1: recorded stdout 'hi' (bot.py:4), re-simulated stdout 'ho' (bot.py:4)"


def test_second_of_numbers_seconds_like_the_state_hashes():
    # (s - 1, s] is second s
    assert [second_of(t) for t in (0, 1, 10**9, 10**9 + 1)] == [0, 1, 1, 2]
