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


# -- two matches by time: the first divergence and `robocon diff` ----------------------------------

STEP = 15_625_000


def hand_made_pair(tmp_path):
    """Match a and match b of test_viewer (b: robot 0 faster after 1.5 s, robot 1 printing
    another line at 2 s, state hashes differing from second 2), written as match files."""
    from test_viewer import write_match

    return (write_match(tmp_path / "a.mcap", seconds=10),
            write_match(tmp_path / "b.mcap", seconds=10, variant=True))


def test_the_first_divergence_is_the_first_differing_body_or_print(tmp_path):
    from robocon.formats.diff import first_divergence
    from robocon.formats.reader import read_match

    a, b = (read_match(p) for p in hand_made_pair(tmp_path))
    div = first_divergence(a, b)
    # Robot 0: x = -2 + 0.4 t in a; in b -2 + 0.6 + 0.5 (t - 1.5) after 1.5 s. First differing step:
    # 97 (1.515625 s), 0.1 * 0.015625 m = 1.6 mm apart; at 10 s, 2.0 against 2.85: 850 mm apart.
    assert not div.same and div.t_ns == 97 * STEP and div.hash_second == 2 and div.inputs == []
    assert [d.text for d in div.here] == [
        "robot 0 first differs at step 97: in a (x -1.39375 m, y 0.00000 m, heading 0.000 deg), in b "
        "(x -1.39219 m, y 0.00000 m, heading 0.000 deg): 1.6 mm apart; at most 850.0 mm apart (at 10.000 s)",
        "robot 1's output differs at line 1: in a stdout 'robot one here' (bot1.py:4), "
        "in b stdout 'robot one there' (bot1.py:4)"]
    # The state hash of second 2 (1-2 s) is not among them: it says in which second, the poses
    # say when; and nothing else differs later (the scores and the result are the same).
    assert div.later == []
    same = first_divergence(a, a)
    assert same.same and same.t_ns is None and same.here == [] and same.hash_second is None


def test_matches_of_different_programs_are_compared_by_time(simulate):
    from robocon.formats.diff import first_divergence

    # The sources differ in a comment only: the inputs say so, and the matches play the same.
    a, _ = simulate({"bot.py": HELLO.format("hi")}, duration=2)
    b, _ = simulate({"bot.py": "# another version\n" + HELLO.format("hi")}, duration=2)
    div = first_divergence(a, b)
    assert div.inputs and div.inputs[0].text.startswith("source bot.py differs at line 1: in a 'import robot")
    # The print moved down a line: bot.py:4 in a, bot.py:5 in b, at the same time.
    assert not div.same and div.here[0].text == ("robot 0's output differs at line 1: in a stdout 'hi' (bot.py:4), "
                                                 "in b stdout 'hi' (bot.py:5)")


def test_robocon_diff_prints_the_first_divergence_and_exits_1(tmp_path):
    from click.testing import CliRunner

    from robocon.cli import cli

    a, b = hand_made_pair(tmp_path)
    out = CliRunner().invoke(cli, ["diff", str(a), str(b)])
    assert out.exit_code == 1, out.output
    lines = out.output.splitlines()
    assert lines[0] == f"a = {a}, b = {b}"
    assert lines[1:3] == ["the state hashes part in second 2 (1-2 s)", "first divergence at 1.516 s:"]
    assert lines[3].startswith("  1.516 s  robot 0 first differs at step 97: in a (x -1.39375 m")
    assert lines[4].startswith("  2.000 s  robot 1's output differs at line 1: in a stdout 'robot one here'")
    assert lines[5:] == []
    same = CliRunner().invoke(cli, ["diff", str(a), str(a)])
    assert same.exit_code == 0 and same.output.splitlines()[-1].startswith("they play the same match")


def test_robocon_diff_of_a_bad_file_is_one_line_and_exits_2(tmp_path):
    from click.testing import CliRunner

    from robocon.cli import cli

    a, _ = hand_made_pair(tmp_path)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a match file")
    for args in ([str(a), str(junk)], [str(tmp_path / "missing.mcap"), str(a)]):
        out = CliRunner().invoke(cli, ["diff", *args])
        assert out.exit_code == 2, out.output
        [line] = out.output.splitlines()
        assert line.startswith("robocon: error: ") and args[0 if "missing" in args[0] else 1] in line
