"""robocon batch (issue 14): many matches, each exactly its `robocon record`, with a results table."""

import csv
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robocon import examples
from robocon.batch import BatchInputError, BatchSpec, lineups, parse_seeds, plan
from robocon.engine.config import match_from_programs
from robocon.results import summary_text

# A robot that drives off at a seed-dependent jitter, and one that prints and stays put.
MOVER = (examples.path("square.py")).read_text()
STAYER = "import time\nimport robot\nR = robot.Robot()\nprint('here in zone', R.zone)\ntime.sleep(2)\nprint('still here')\n"
CRASHER = "import time\nimport robot\nR = robot.Robot()\ntime.sleep(1)\nraise ValueError('boom')\n"
# One C call that never returns (no simulated time passes in it): the backstop ends the match.
HANGER = "import itertools\nimport time\nimport robot\nR = robot.Robot()\ntime.sleep(1)\nsum(itertools.count())\n"


def robocon(*args, cwd, timeout=300, **kwargs):
    return subprocess.run([sys.executable, "-m", "robocon", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, **kwargs)


@pytest.fixture(scope="module")
def eight(tmp_path_factory):
    """The batch of the issue: 2 programs x 4 seeds, 10 s each, with -j 2 (run once)."""
    folder = tmp_path_factory.mktemp("eight")
    (folder / "mover.py").write_text(MOVER)
    (folder / "stayer.py").write_text(STAYER)
    done = robocon("batch", "mover.py", "stayer.py", "--seeds", "0-3", "--duration", "10", "-j", "2",
                   "-o", "out", cwd=folder)
    assert done.returncode == 0, done.stderr
    return folder, done


NAMES = [f"s00{seed}_z0-mover_z1-stayer.mcap" for seed in range(4)]


def test_every_match_is_its_record_byte_for_byte(eight):
    folder, done = eight
    out = folder / "out"
    assert sorted(p.name for p in out.glob("*.mcap")) == NAMES
    assert not list(out.glob("*.partial"))
    for seed, name in enumerate(NAMES):
        rec = robocon("record", "mover.py", "stayer.py", "--seed", str(seed), "--duration", "10", "-q",
                      "-o", f"rec{seed}.mcap", cwd=folder)
        assert rec.returncode == 0, rec.stderr
        assert (folder / f"rec{seed}.mcap").read_bytes() == (out / name).read_bytes(), name
    # Four seeds are four different matches (the noise is seeded).
    assert len({(out / n).read_bytes() for n in NAMES}) == 4


def test_csv_and_json_match_info_json_of_each_file(eight):
    folder, done = eight
    out = folder / "out"
    with open(out / "results.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    table = json.loads((out / "results.json").read_text())["matches"]
    assert [r["file"] for r in rows] == NAMES == [r["file"] for r in table]
    import hashlib

    for row, entry in zip(rows, table):
        info = robocon("info", str(out / row["file"]), "--json", cwd=folder)
        summary = json.loads(info.stdout)
        assert int(row["seed"]) == summary["seed"] == entry["seed"]
        assert float(row["duration"]) == summary["duration"] == 10.0
        assert row["status"] == summary["status"] == "complete"
        assert float(row["recorded_until"]) == 10.0
        assert row["sha256"] == hashlib.sha256((out / row["file"]).read_bytes()).hexdigest() == entry["sha256"]
        for robot in summary["robots"]:
            z = robot["zone"]
            assert row[f"zone{z}_program"] == robot["program"] == ["mover.py", "stayer.py"][z]
            assert row[f"zone{z}_status"] == robot["status"]
            assert row[f"zone{z}_exit_code"] == str(robot.get("exit_code", ""))
        assert {str(z): int(row[f"zone{z}_score"]) for z in range(4)} == summary["scores"] == entry["scores"]
        assert entry["robots"] == summary["robots"]
        points = {}
        for item in summary["breakdown"]:
            if item["team"] is not None:
                points.setdefault(str(item["team"]), {}).setdefault(item["for"], 0)
                points[str(item["team"])][item["for"]] += item["points"]
        assert {t: d for t, d in entry["breakdown"].items() if d} == points
    # the stayer finishes (exit code 0) in every match; zones 2 and 3 are empty.
    assert all(r["zone1_status"] == "finished" and r["zone1_exit_code"] == "0" for r in rows)
    assert all(r["zone2_program"] == "" and r["zone3_program"] == "" for r in rows)


def test_a_complete_matchs_row_from_its_result_is_its_row_from_the_file(eight):
    """Catches a row built from the recording's result that says other than the file: for every
    file of the batch, the row from its result record equals the row read from the file, and a
    result that is not complete is refused (such a row must come from the file)."""
    import dataclasses

    from robocon.formats.reader import read_match_bytes
    from robocon.formats.records import Status
    from robocon.results import row_from_file, row_from_result

    folder, _ = eight
    for name in NAMES:
        data = (folder / "out" / name).read_bytes()
        log = read_match_bytes(data, name)
        assert log.result.status == Status.COMPLETE
        config = log.inputs["config"]
        assert row_from_result(name, data, log.result, config["seed"], config["duration"]) == row_from_file(name, data)
    with pytest.raises(ValueError):
        row_from_result(name, data, dataclasses.replace(log.result, status=Status.ABORTED), 0, 10.0)


def test_end_summary_per_program(eight):
    folder, done = eight
    lines = done.stdout.splitlines()
    assert lines[0].split()[:6] == ["program", "robots", "mean", "sd", "wins", "crashes"]
    table = json.loads((folder / "out" / "results.json").read_text())["matches"]
    mover = [m["scores"]["0"] for m in table]
    stayer = [m["scores"]["1"] for m in table]
    by_program = {line.split()[0]: line.split() for line in lines[1:3]}
    assert by_program["mover.py"][1] == "4" and float(by_program["mover.py"][2]) == pytest.approx(sum(mover) / 4, abs=0.005)
    assert float(by_program["stayer.py"][2]) == pytest.approx(sum(stayer) / 4, abs=0.005)
    assert int(by_program["mover.py"][4]) == sum(a > b for a, b in zip(mover, stayer))
    assert "8 matches" not in done.stdout and "4 of 4 matches" in done.stdout


def test_summary_numbers_by_hand():
    def row(a, b, status="crashed"):
        return {"status": "complete", "abort_zone": None, "scores": {"0": a, "1": b, "2": 0, "3": 0},
                "robots": [{"zone": 0, "program": "a.py", "status": "finished"},
                           {"zone": 1, "program": "b.py", "status": status}]}

    rows = [row(3, 1), row(1, 1, "running"), row(5, 7)]
    swapped = {"status": "aborted", "abort_zone": 1, "scores": {"0": 0, "1": 2, "2": 0, "3": 0},
               "robots": [{"zone": 0, "program": "b.py", "status": "running"},
                          {"zone": 1, "program": "a.py", "status": "running"}]}
    lines = summary_text(rows + [swapped]).splitlines()
    a = lines[1].split()
    b = lines[2].split()
    # a.py: scores 3, 1, 5, 2: mean 2.75, population sd sqrt(((.25)^2+(1.75)^2+(2.25)^2+(.75)^2)/4) = 1.479;
    # wins: 3>1 and 2>0 (a tie is no win); crashes: the abort named its zone (1) in the last match.
    assert a == ["a.py", "4", "2.75", "1.48", "2", "1", "3.00", "2.00", "-", "-"]
    # b.py: 1, 1, 7, 0: mean 2.25, sd sqrt((2 * 1.25^2 + 4.75^2 + 2.25^2) / 4) = sqrt(7.6875) = 2.773;
    # wins: 7>5; crashes: two "crashed" statuses.
    assert b == ["b.py", "4", "2.25", "2.77", "1", "2", "0.00", "3.00", "-", "-"]


def test_seeds_ranges_and_lists():
    assert parse_seeds("0-3") == (0, 1, 2, 3)
    assert parse_seeds("5, 2,9-10") == (5, 2, 9, 10)
    for bad in ("3-1", "x", "1,,2", "-1", "1-2-3", "2,2"):
        with pytest.raises(BatchInputError):
            parse_seeds(bad)


def test_rotations_and_every_assignment(tmp_path):
    for name in ("a.py", "b.py"):
        (tmp_path / name).write_text(STAYER)
    match = match_from_programs(["a.py", "b.py"], tmp_path)
    turns = [[(r.zone, r.program) for r in m.robots] for m in lineups(match, "rotations")]
    assert turns == [[(0, "a.py"), (1, "b.py")], [(1, "a.py"), (2, "b.py")],
                     [(2, "a.py"), (3, "b.py")], [(0, "b.py"), (3, "a.py")]]
    assert len(lineups(match, "all")) == 4 * 3
    planned = plan(BatchSpec((match,), (0, 1), "all", 10.0))
    assert len(planned) == 24 and len({p.name for p in planned}) == 24
    assert planned[0].name == "s000_z0-a_z1-b.mcap" and planned[0].match.duration == 10.0
    # Four robots of one program rotated are one line-up: run once per seed.
    same = match_from_programs(["a.py"] * 4, tmp_path)
    assert len(plan(BatchSpec((same,), (0, 1, 2), "rotations"))) == 3


def test_bad_input_is_one_line_exit_2_before_any_match(tmp_path):
    (tmp_path / "a.py").write_text(STAYER)
    (tmp_path / "b.toml").write_text('programs = ["a.py"]\nseed = 3\n')
    cases = [
        (["batch", "a.py", "missing.py", "--seeds", "0-3"], "missing.py"),
        (["batch", "a.py", "--seeds", "9-2"], "--seeds: the range 9-2 runs backwards"),
        (["batch", "a.py", "--seeds", "0-1", "--scheduler", "tcp://127.0.0.1:9"], "127.0.0.1:9"),
        (["batch", "--match", "nowhere.toml"], "nowhere.toml"),
        (["batch", "--batch", "b.toml"], "b.toml: unknown key 'seed'"),
    ]
    for args, named in cases:
        done = robocon(*args, "-o", "out", cwd=tmp_path, timeout=120)
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2, (args, done.stderr)
        assert len(lines) == 1 and named in lines[0], (args, done.stderr)
        assert not list(tmp_path.glob("out/*.mcap"))


def test_an_existing_batch_is_not_overwritten_without_resume(eight, tmp_path):
    folder, _ = eight
    before = (folder / "out" / NAMES[0]).read_bytes()
    done = robocon("batch", "mover.py", "stayer.py", "--seeds", "0-3", "--duration", "10", "-o", "out", cwd=folder)
    assert done.returncode == 2 and "--resume" in done.stderr
    assert (folder / "out" / NAMES[0]).read_bytes() == before


def test_a_crash_and_a_hang_end_only_their_matches(tmp_path):
    for name, source in {"good.py": STAYER, "crash.py": CRASHER, "hang.py": HANGER}.items():
        (tmp_path / name).write_text(source)
    leagues = tmp_path / "league"
    leagues.mkdir()
    for n, (a, b) in enumerate([("good.py", "crash.py"), ("good.py", "hang.py"), ("good.py", "good.py")]):
        (leagues / f"m{n}.toml").write_text(f'duration = 4\n[[robots]]\nprogram = "../{a}"\n'
                                            f'[[robots]]\nprogram = "../{b}"\n')
    done = robocon("batch", "--match", "league", "--seeds", "0-1", "-j", "2", "--wall-limit", "1", "-o", "out",
                   cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    table = json.loads((tmp_path / "out" / "results.json").read_text())["matches"]
    assert len(table) == 6
    by_pair = {}
    for m in table:
        by_pair.setdefault(tuple(m["zones"][z] for z in ("0", "1")), []).append(m)
    crash = by_pair[("../good.py", "../crash.py")]
    hang = by_pair[("../good.py", "../hang.py")]
    good = by_pair[("../good.py", "../good.py")]
    assert [m["status"] for m in crash + good] == ["complete"] * 4
    assert all(m["robots"][1]["status"] == "crashed" and m["robots"][1]["error"]["type"] == "ValueError" for m in crash)
    for m in hang:
        assert m["status"] == "aborted" and m["abort_zone"] == 1 and "robot 1" in m["abort"]
        assert 1.0 <= m["recorded_until"] < 4.0
    lines = {line.split()[0]: line.split() for line in done.stdout.splitlines()[1:4]}
    assert lines["../crash.py"][5] == "2" and lines["../hang.py"][5] == "2" and lines["../good.py"][5] == "0"


def _wait_for(predicate, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.1)
    return False


def test_ctrl_c_keeps_the_finished_and_resume_does_the_rest(eight, tmp_path):
    folder, _ = eight
    for name in ("mover.py", "stayer.py"):
        shutil.copy(folder / name, tmp_path / name)
    args = ["mover.py", "stayer.py", "--seeds", "0-3", "--duration", "10", "-j", "1", "-o", "out"]
    process = subprocess.Popen([sys.executable, "-m", "robocon", "batch", *args], cwd=tmp_path,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert _wait_for(lambda: (tmp_path / "out" / NAMES[0]).exists(), 120)
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, stderr
    assert "--resume" in stderr
    table = json.loads((tmp_path / "out" / "results.json").read_text())["matches"]
    finished = [m["file"] for m in table]
    assert 1 <= len(finished) < 4 and finished == NAMES[:len(finished)]
    assert all(m["status"] == "complete" for m in table)
    kept = {n: (tmp_path / "out" / n).stat().st_mtime_ns for n in finished}
    done = robocon("batch", *args, "--resume", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert f"kept {len(finished)} finished matches" in done.stderr
    assert {n: (tmp_path / "out" / n).stat().st_mtime_ns for n in finished} == kept    # not recorded again
    for name in NAMES:      # and every file is the one the uninterrupted batch made
        assert (tmp_path / "out" / name).read_bytes() == (folder / "out" / name).read_bytes()
    table = json.loads((tmp_path / "out" / "results.json").read_text())["matches"]
    assert table == json.loads((folder / "out" / "results.json").read_text())["matches"]


def test_resume_records_again_a_match_whose_program_changed(tmp_path):
    (tmp_path / "a.py").write_text(STAYER)
    args = ["a.py", "--seeds", "0-1", "--duration", "3", "-o", "out"]
    assert robocon("batch", *args, cwd=tmp_path).returncode == 0
    first = {p.name: p.read_bytes() for p in (tmp_path / "out").glob("*.mcap")}
    (tmp_path / "a.py").write_text(STAYER.replace("still here", "still HERE"))
    done = robocon("batch", *args, "--resume", cwd=tmp_path)
    assert done.returncode == 0 and "kept" not in done.stderr
    again = {p.name: p.read_bytes() for p in (tmp_path / "out").glob("*.mcap")}
    assert again.keys() == first.keys() and all(again[n] != first[n] for n in first)


def test_a_worker_gets_its_next_match_before_the_finished_one_is_read(tmp_path, monkeypatch):
    """Catches serial work in the command line between matches: reading a finished match's row
    (its whole file) must come after the worker that recorded it has its next match, or the
    worker idles meanwhile (with -j 1, every match waits for the one before to be read)."""
    from types import SimpleNamespace

    from robocon import workers
    from robocon.batch import BatchSpec, plan
    from robocon.workers import job_for, run_local

    (tmp_path / "a.py").write_text(STAYER)
    planned = plan(BatchSpec((match_from_programs([str(tmp_path / "a.py")], tmp_path),), seeds=(0, 1, 2),
                             duration=1))
    seen = []
    give = workers._Worker.give
    monkeypatch.setattr(workers._Worker, "give", lambda self, name, job: (seen.append(("give", name)),
                                                                          give(self, name, job)))
    jobs = [(p.name, job_for(p.match, tmp_path / p.name, 10.0, None)) for p in planned]
    run_local(jobs, 1, lambda outcome: seen.append(("read", outcome.name)), SimpleNamespace(count=0))
    a, b, c = (p.name for p in planned)
    assert seen == [("give", a), ("give", b), ("read", a), ("give", c), ("read", b), ("read", c)]


def test_the_same_batch_on_a_dask_cluster_gives_the_same_table_and_files(eight, tmp_path):
    distributed = pytest.importorskip("distributed")
    folder, _ = eight
    # The programs in a folder of their own, elsewhere: the workers get them with each task.
    for name in ("mover.py", "stayer.py"):
        shutil.copy(folder / name, tmp_path / name)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  scheduler_port=0, silence_logs=40) as cluster:
        done = robocon("batch", "mover.py", "stayer.py", "--seeds", "0-3", "--duration", "10",
                       "--scheduler", cluster.scheduler_address, "-o", "out", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert f"8 matches on the cluster at {cluster.scheduler_address}" not in done.stderr
    assert "4 matches on the cluster" in done.stderr
    for name in NAMES:
        assert (tmp_path / "out" / name).read_bytes() == (folder / "out" / name).read_bytes(), name
    assert (tmp_path / "out" / "results.csv").read_text() == (folder / "out" / "results.csv").read_text()
    assert (tmp_path / "out" / "results.json").read_text() == (folder / "out" / "results.json").read_text()
    assert done.stdout == eight[1].stdout


def test_a_batch_file_gives_the_options_and_the_command_line_wins(tmp_path):
    (tmp_path / "bots").mkdir()
    (tmp_path / "bots" / "a.py").write_text(STAYER)
    (tmp_path / "night.toml").write_text('programs = ["bots/a.py", "bots/a.py"]\nseeds = [4, 2]\n'
                                         'duration = 2\noutput = "night"\nrotate = true\njobs = 1\n')
    done = robocon("batch", "--batch", "night.toml", "--seeds", "4", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    table = json.loads((tmp_path / "night" / "results.json").read_text())["matches"]
    # seed 4 only (the command line's), the 4 rotations of two copies of one program.
    assert [(m["seed"], m["duration"], sorted(m["zones"])) for m in table] == [
        (4, 2.0, ["0", "1"]), (4, 2.0, ["1", "2"]), (4, 2.0, ["2", "3"]), (4, 2.0, ["0", "3"])]
    assert all(set(m["zones"].values()) == {"bots/a.py"} for m in table)


def test_output_to_an_fsspec_url_and_resume_from_it(tmp_path):
    (tmp_path / "a.py").write_text(STAYER)
    remote = tmp_path / "remote" / "night"
    args = ["a.py", "--seeds", "0-1", "--duration", "2", "-o", remote.as_uri()]
    done = robocon("batch", *args, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in remote.iterdir()) == ["results.csv", "results.json", "s000_z0-a.mcap",
                                                         "s001_z0-a.mcap"]
    assert not (tmp_path / "batch").exists()
    import hashlib

    table = json.loads((remote / "results.json").read_text())["matches"]
    assert [m["sha256"] for m in table] == [hashlib.sha256((remote / m["file"]).read_bytes()).hexdigest()
                                            for m in table]
    refused = robocon("batch", *args, cwd=tmp_path)
    assert refused.returncode == 2 and "already holds s000_z0-a.mcap (and 1 more)" in refused.stderr
    again = robocon("batch", *args, "--resume", cwd=tmp_path)
    assert again.returncode == 0 and "kept 2 finished matches" in again.stderr, again.stderr
    assert json.loads((remote / "results.json").read_text())["matches"] == table


def test_untrusted_batch_is_record_untrusted(tmp_path):
    (tmp_path / "a.py").write_text(STAYER)
    done = robocon("batch", "a.py", "--seeds", "3", "--duration", "2", "--untrusted", "-o", "out", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    for flags, name in ((["--untrusted"], "u.mcap"), ([], "t.mcap")):
        rec = robocon("record", "a.py", "--seed", "3", "--duration", "2", "-q", *flags, "-o", name, cwd=tmp_path)
        assert rec.returncode == 0, rec.stderr
    batch = (tmp_path / "out" / "s003_z0-a.mcap").read_bytes()
    assert batch == (tmp_path / "u.mcap").read_bytes() != (tmp_path / "t.mcap").read_bytes()


def test_a_batch_match_tells_its_progress_a_few_times_a_second(tmp_path, monkeypatch):
    """Each progress message wakes the recording process and the command line: a batch's match
    (whose bar refreshes some 10 times a second) sends one at most every PROGRESS_EVERY wall
    seconds, and its last; a job without progress_every (record's) one every simulated second."""
    from robocon.engine import child
    from robocon.engine.config import from_dict
    from robocon.engine.match import run_match
    from robocon.formats.stream import StreamWriter
    from robocon.workers import PROGRESS_EVERY, job_for

    (tmp_path / "a.py").write_text(STAYER)
    match = plan(BatchSpec((match_from_programs([str(tmp_path / "a.py")], tmp_path),), seeds=(0,),
                           duration=10))[0].match
    clock = []      # each look at the wall clock finds it a quarter of PROGRESS_EVERY later
    monkeypatch.setattr(child, "_wall", lambda: (clock.append(None), len(clock) * PROGRESS_EVERY / 4)[1])

    def progress(job):
        sent = []
        conn = type("Conn", (), {"send_bytes": staticmethod(sent.append)})
        with open(tmp_path / "dumps", "wb") as dump:
            child._run(conn, [0, 0, 0], dump, {**job, "output": "m.mcap", "dump_after": 20.0}, from_dict, run_match,
                       StreamWriter)
        assert sent[-1][:1] == b"D"
        return [json.loads(frame[1:])[0] for frame in sent if frame[:1] == b"G"]

    job = job_for(match, tmp_path / "m.mcap", 10.0, None)
    assert job["progress_every"] == PROGRESS_EVERY
    assert progress(job) == [1, 5, 9, 10]       # at 0, 1, 2 times PROGRESS_EVERY, then the last
    assert progress({**job, "progress_every": None}) == list(range(1, 11))


# -- progress (as record's: tests/test_cli_conventions.py) -------------------------------------------

BATCH_LINE = r"robocon: (\d+)% \((\d+) of (\d+) matches, (\d+) failed, (\d+\.\d) matches/min, ETA (\d+:\d\d:\d\d)\)"


def test_batch_progress_lines_by_hand(monkeypatch):
    """Off a terminal: a line each time another tenth of the batch is done, saying the matches
    done, failed, the rate of the matches run here (not those kept by --resume) and the ETA."""
    from robocon import console

    now = [100.0]
    monkeypatch.setattr(console.time, "monotonic", lambda: now[0])
    lines = []
    progress = console.BatchProgress(20, colour=False, write=lines.append, terminal=False)
    for done in range(6, 21):           # 5 kept from before, then a match every 4 s, every 5th failing
        now[0] += 4.0
        progress.done(done, 5, (done - 5) // 5)
    assert lines[0] == "robocon: 30% (6 of 20 matches, 0 failed, 15.0 matches/min, ETA 0:00:56)\n"
    assert [re.fullmatch(BATCH_LINE, line.rstrip("\n")).group(1, 2, 4) for line in lines] == [
        ("30", "6", "0"), ("40", "8", "0"), ("50", "10", "1"), ("60", "12", "1"), ("70", "14", "1"),
        ("80", "16", "2"), ("90", "18", "2"), ("100", "20", "3")]
    assert all("15.0 matches/min" in line for line in lines)     # 1 match / 4 s, the kept not counted
    assert lines[-1].endswith("ETA 0:00:00)\n")


def test_batch_progress_off_a_terminal_is_a_line_every_ten_percent(tmp_path):
    (tmp_path / "a.py").write_text(STAYER)
    done = robocon("batch", "a.py", "--seeds", "0-9", "--duration", "1", "-j", "2", "-o", "out", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    first, *lines = done.stderr.splitlines()
    assert first == "robocon: 10 matches on 2 local workers, into out/"
    assert len(lines) == 10
    for k, line in enumerate(lines, 1):
        found = re.fullmatch(BATCH_LINE, line)
        assert found, line
        assert found.group(1, 2, 3, 4) == (str(10 * k), str(k), "10", "0") and float(found.group(5)) > 0
    assert "\x1b[" not in done.stderr


def test_batch_progress_on_a_terminal_is_the_bar_record_shows(tmp_path):
    """On a terminal: rich's bar, as record's, with the percentage (never going back while matches
    run side by side), matches done and failed, matches per minute and the ETA; gone before the
    summary."""
    from test_cli_conventions import run_on_a_terminal

    (tmp_path / "a.py").write_text(STAYER)
    status, out = run_on_a_terminal(["batch", "a.py", "--seeds", "0-3", "--duration", "5", "-j", "2", "-o", "out"],
                                    tmp_path, {"NO_COLOR": None})
    assert status == 0, out
    assert re.search(r"\x1b\[[0-9;]*35m", out)       # coloured, as record's bar
    plain = re.sub(r"\x1b\[[0-9;]*m", "", out)
    bars = re.findall(r"batch \S* +(\d+)% +(\d)/4 matches, (\d) failed +(\S+) matches/min ETA (\S+)", plain)
    assert len(bars) >= 3, plain
    percents = [int(p) for p, *_ in bars]
    assert percents == sorted(percents) and percents[0] < 100 and bars[-1][:3] == ("100", "4", "0")
    assert all(float(rate) > 0 for *_, rate, _ in bars if rate != "...")
    assert all(re.fullmatch(r"\d:\d\d:\d\d|-:--:--", eta) for *_, eta in bars)
    assert "% (" not in plain                          # no lines, the bar alone
    assert re.search(r"\x1b\[2Kprogram +robots", plain)  # the bar is cleared for the summary


def test_batch_progress_bar_obeys_no_color(tmp_path):
    from test_cli_conventions import run_on_a_terminal

    (tmp_path / "a.py").write_text(STAYER)
    status, out = run_on_a_terminal(["batch", "a.py", "--seeds", "0-1", "--duration", "2", "-o", "out"], tmp_path,
                                    {"NO_COLOR": "1"})
    assert status == 0 and "matches/min" in out
    assert "\x1b[" in out and not re.search(r"\x1b\[[0-9;]*m", out), out

