"""What a program sees of its process (SPEC 3) is the same from every folder and on every machine,
and the data files it reads from its folder travel in the match file (SPEC 6, "Reproducible
anywhere"; issue 9).

The expected lines are worked out from the spec: the program's folder is /robot, its argv is its
own file name, its pid is 1000 + its zone, its environment the fixed one of engine/process.py.
"""

import os
import subprocess
import sys
import textwrap

from robocon.engine.config import load_match
from robocon.engine.match import run_match
from robocon.verify import verify
from robocon.formats.reader import read_match

from conftest import events, prints, write_match

SHOW = """\
import os, sys
print(sys.argv)
print(os.getcwd())
print(__file__)
print(sys.path[0])
print(os.getpid(), os.getppid())
print(sorted(os.environ.items()))
print(os.environ.get("HOME"), os.getenv("USER"))
print(os.path.abspath("notes.txt"))
import helper
print(helper.where)
"""
HELPER = "import os\nwhere = os.path.dirname(__file__)\n"

ENV = [("HOME", "/root"), ("LANG", "C.UTF-8"), ("PATH", "/usr/local/bin:/usr/bin:/bin"), ("PWD", "/robot"),
       ("TZ", "UTC"), ("USER", "root")]


def _record_from(cwd, match_path, out):
    env = dict(os.environ, PYTHONHASHSEED="0", HOME=str(cwd), ROBOCON_TEST_NOISE=str(cwd))
    proc = subprocess.run([sys.executable, "-m", "robocon", "record", "--match", str(match_path), "-q",
                           "-o", str(out)], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out.read_bytes()


def test_the_process_looks_the_same_from_two_folders(tmp_path):
    match = write_match(tmp_path / "m", {"bots/show.py": SHOW}, files={"bots/helper.py": HELPER},
                        duration=1, robots='[[robots]]\nprogram = "bots/show.py"\nzone = 2\n')
    (tmp_path / "a").mkdir()
    (tmp_path / "b" / "deeper").mkdir(parents=True)
    first = _record_from(tmp_path / "a", match, tmp_path / "a" / "one.mcap")
    second = _record_from(tmp_path / "b" / "deeper", match, tmp_path / "b" / "two.mcap")
    assert first == second
    log = read_match(tmp_path / "a" / "one.mcap")
    assert prints(log, 2) == [
        "['show.py']",
        "/robot",
        "/robot/show.py",
        "/robot",
        "1002 1",
        str(ENV),
        "/root root",
        "/robot/notes.txt",
        "/robot",
    ]


def test_two_robots_each_have_their_own_pid_argv_and_environment(simulate):
    program = """\
    import os, sys
    os.environ["MINE"] = str(os.getpid())
    sys.argv.append("x")
    import time; time.sleep(0.1)
    print(os.getpid(), os.environ["MINE"], sys.argv)
    """
    log, _ = simulate({"a.py": program, "b.py": program}, duration=1)
    assert prints(log, 0) == ["1000 1000 ['a.py', 'x']"]
    assert prints(log, 1) == ["1001 1001 ['b.py', 'x']"]
    assert "MINE" not in os.environ


READER = """\
import os
print(open("data.txt").read().strip())
with open(os.path.join(os.path.dirname(__file__), "data.txt"), "rb") as f:
    print(f.read())
print(open("/robot/sub/table.csv").readlines())
print(os.path.exists("data.txt"), os.path.isfile("sub/table.csv"), os.path.isdir("sub"), os.path.exists("nope.txt"))
print(os.path.getsize("data.txt"), sorted(os.listdir("sub")))
try:
    open("nope.txt")
except FileNotFoundError as e:
    print("missing", e.filename)
"""


def test_data_files_are_embedded_and_verify_replays_them(tmp_path):
    match = write_match(tmp_path, {"reader.py": READER},
                        files={"data.txt": "hello 2019\n", "sub/table.csv": "a,b\n1,2\n"}, duration=1)
    out = tmp_path / "match.mcap"
    run_match(load_match(match), out)
    log = read_match(out)
    expected = [
        "hello 2019",
        "b'hello 2019\\n'",
        "['a,b\\n', '1,2\\n']",
        "True True True False",
        "11 ['table.csv']",
        "missing nope.txt",
    ]
    assert prints(log, 0) == expected
    assert log.files == {"data.txt": b"hello 2019\n", "sub/table.csv": b"a,b\n1,2\n", "sub": ["table.csv"]}
    # The files are gone from the disk: the re-simulation reads them from the match file alone.
    (tmp_path / "data.txt").unlink()
    (tmp_path / "sub" / "table.csv").unlink()
    (tmp_path / "sub").rmdir()
    verdict = verify(out)
    assert verdict.identical, verdict.message


def test_writes_stay_in_the_match_and_are_the_robots_own(simulate, tmp_path):
    writer = """\
    with open("log.txt", "w") as f:
        f.write("one\\n")
    with open("log.txt", "a") as f:
        print("two", file=f)
    print(repr(open("log.txt").read()))
    import os
    os.rename("log.txt", "old.txt")
    print(os.path.exists("log.txt"), open("old.txt").read().split())
    os.mkdir("out")
    open("out/x.bin", "wb").write(bytes([1, 2]))
    print(os.listdir("out"), open("out/x.bin", "rb").read())
    os.remove("out/x.bin")
    os.rmdir("out")
    print(os.path.exists("out"))
    """
    reader = """\
    import time, os
    time.sleep(0.5)
    print(os.path.exists("old.txt"), os.path.exists("log.txt"))
    """
    log, _ = simulate({"w.py": writer, "r.py": reader}, duration=1)
    assert prints(log, 0) == [
        "'one\\ntwo\\n'",
        "False ['one', 'two']",
        "['x.bin'] b'\\x01\\x02'",
        "False",
    ]
    assert prints(log, 1) == ["False False"]       # robot 1 never sees robot 0's files
    folder = tmp_path / "m0"
    assert not (folder / "log.txt").exists() and not (folder / "old.txt").exists()
    warnings = [e.data["message"] for e in events(log, "warning", 0)]
    assert warnings == ["/robot/log.txt: files a program writes are kept in the simulation for this match "
                        "only, not saved to disk"]


def test_paths_outside_the_folder_are_refused(simulate):
    program = """\
    for path in ("../secret.txt", "sub/../../x"):
        try:
            open(path)
        except PermissionError as e:
            print(e.filename, e.strerror)
    """
    log, _ = simulate({"p.py": program}, duration=1)
    why = "outside the program's folder: a robot program reads and writes files in its own folder only"
    assert prints(log, 0) == [f"../secret.txt {why}", f"sub/../../x {why}"]


def test_traceback_print_exc_shows_the_programs_own_lines(tmp_path):
    # traceback reads lines through linecache: from the recorded source, not a path on disk.
    program = textwrap.dedent("""\
    import traceback
    try:
        1 / 0
    except ZeroDivisionError:
        traceback.print_exc()
    """)
    match = write_match(tmp_path / "m", {"tb.py": program}, duration=1)
    old = os.getcwd()
    os.chdir(tmp_path)           # a folder where "tb.py" is not
    try:
        outcome = run_match(load_match(match), tmp_path / "m" / "x.mcap")
    finally:
        os.chdir(old)
    lines = [line.text for line in read_match(outcome.path).logs if line.stream == "stderr"]
    assert lines == [
        "Traceback (most recent call last):",
        '  File "tb.py", line 3, in <module>',
        "    1 / 0",
        "    ~~^~~",
        "ZeroDivisionError: division by zero",
    ]
