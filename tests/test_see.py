"""R.see() inside a match: latency, timestamps, the log record, and the robot's own tables."""

import pytest

from conftest import events, prints, see_records

EPOCH = 1_552_730_400


def test_latency_and_timestamps(simulate):
    log, _ = simulate({"eye.py": """
        import time
        import robot
        R = robot.Robot()
        t0 = time.time()
        markers, times = R.see(stats=True)
        t1 = time.time()
        print(repr(t0), repr(t1), sorted(times))
        print(repr(markers[0].timestamp), sum(times.values()))
        R.see(res=(1296, 736))
        print(repr(time.time()))
    """}, duration=5)
    t0, t1, keys = prints(log, 0)[0].split(" ", 2)
    # Robot() costs 20 us, so t0 reads 20 us. see() captures right after that clock read (at 30 us)
    # and returns 0.64 s later (latency at 640 px width); t1 reads 0.64003 s.
    assert float(t0) == pytest.approx(EPOCH + 20e-6, abs=1e-6)
    assert float(t1) == pytest.approx(EPOCH + 30e-6 + 0.64, abs=1e-6)
    assert keys == "['cam', 'find_markers', 'manipulation']"
    stamp, total = prints(log, 0)[1].split()
    assert float(stamp) == pytest.approx(EPOCH + 30e-6, abs=1e-6)
    assert float(total) == pytest.approx(0.64)
    # The t1 read ends at 0.64004 s; two prints (50 us each) later the second see() captures at
    # 0.64014 s and, 1296 px wide, returns 0.64 * 1296 / 640 = 1.296 s later: at 1.93614 s.
    (last,) = [float(v) for v in prints(log, 0)[2:]]
    assert last == pytest.approx(EPOCH + 1.93614, abs=1e-6)
    records = see_records(log)
    assert [(t, r["t_capture"], r["t_return"], r["res"]) for t, r in records] == [
        (30_000, 30_000, 640_030_000, [640, 480]),
        (640_140_000, 640_140_000, 1_936_140_000, [1296, 736])]


# The robot exactly on its configured start, and a camera whose corners do not wobble.
EXACT = "[robots.start]\njitter_xy = 0\njitter_heading = 0\n[robots.camera]\ncorner_noise = 0\n"
EYE = """
    import robot
    R = robot.Robot()
    for m in R.see():
        print(m.info.code, m.info.marker_type, m.info.token_type, m.info.offset,
              round(m.dist, 4), round(m.rot_y, 3) + 0.0, round(m.centre.polar.rot_x, 2))
"""


def test_see_from_the_zone_start(simulate):
    # Zone 0's robot faces east from (-2.75, 0): its camera, 0.2 m up and 0.2 m ahead at x = -2.55,
    # sees fool's gold 48 at (-1.625, 0), whose -x face is at x = -1.68: 0.87 m ahead and 0.145 m
    # below the camera, so its true distance is hypot(0.87, 0.145) = 0.882 m, straight ahead.
    # The 2019 library told libkoki the marker is 0.1 m wide, not 0.0833: it reads 1.2 x 0.882.
    robots = '[[robots]]\nprogram = "eye.py"\n' + EXACT
    log, _ = simulate({"eye.py": EYE}, duration=1, robots=robots)
    assert prints(log, 0) == ["48 token fools-gold 16 1.0584 0.0 -9.46"]
    (_, record), = see_records(log)
    assert record["camera"]["position"] == pytest.approx([-2.55, 0.0, 0.2])
    # The record keeps what the robot was told and where the marker really is (for the viewer).
    assert [(s["code"], s["face"], s["dist"], s["world"]) for s in record["seen"]] == [
        (48, "-x", 1.058401, [-1.68, 0.0, 0.055])]
    reasons = {r["reason"] for r in record["rejected"]}
    assert reasons <= {"outside image", "occluded", "too small", "blurred"} and "too small" in reasons
    # With the library's distances as it meant them: the true distance.
    log, _ = simulate({"eye.py": EYE}, duration=1, robots=robots + 'assumed_marker_width = "true"\n')
    assert prints(log, 0) == ["48 token fools-gold 16 0.882 0.0 -9.46"]


def test_the_real_robot_is_never_exact(simulate):
    # Put down by hand (seeded) and seen through wobbling corners: near the exact numbers, but
    # no number comes out exactly 0 by symmetry (the 2019 Blockly library divided by rot_y).
    log, _ = simulate({"eye.py": EYE.replace("round(m.dist, 4), round(m.rot_y, 3) + 0.0", "m.dist, m.rot_y")},
                      duration=1)
    ((code, *_, dist, rot_y, rot_x),) = [line.split() for line in prints(log, 0)]
    assert code == "48"
    assert float(dist) == pytest.approx(1.0584, rel=0.05) and float(dist) != 1.0584
    assert abs(float(rot_y)) < 1.5 and float(rot_y) != 0.0
    assert float(rot_x) == pytest.approx(-9.46, abs=1.0)


def test_invalid_resolution(simulate):
    log, _ = simulate({"eye.py": """
        import robot
        R = robot.Robot()
        for res in [(100, 100), "hd", (480, 640)]:
            try:
                R.see(res=res)
            except ValueError as e:
                print(e)
        try:
            R.see(res=[640, 480])
        except TypeError as e:
            print("TypeError", e)
        # None keeps the camera's resolution, and the markers say res None; floats equal to a
        # resolution are that resolution, and the markers say what was asked.
        print([m.res for m in R.see(res=None)], [m.res for m in R.see(res=(640.0, 480.0))])
    """}, duration=3)
    # As the 2019 library: a list is not hashable, so looking it up in the table raised TypeError.
    assert prints(log, 0) == ["Invalid resolution: (100, 100)", "Invalid resolution: hd",
                              "Invalid resolution: (480, 640)", "TypeError unhashable type: 'list'",
                              "[None] [(640.0, 480.0)]"]


def test_other_resolutions_work_with_one_warning(simulate):
    # On the 2019 robot see() at any resolution but 640 x 480 raised UnboundLocalError and hung
    # every later see(); here it works, and a warning (once per robot) says what the robot did.
    log, _ = simulate({"eye.py": """
        import robot
        R = robot.Robot()
        print(len(R.see(res=(1296, 736))), len(R.see(res=(1920, 1440))), len(R.see()))
    """, "usb.py": """
        import robot
        R = robot.Robot(use_usb_camera=True)
        print(len(R.see(res=(1296, 736))) > 0)
    """}, duration=8)
    assert prints(log, 0)[0].split()[2] == "1"
    warnings = [e for e in log.events if e.kind == "warning"]
    assert [(e.zone, e.data["line"]) for e in warnings] == [(0, 4)]      # the USB camera's path worked
    assert "UnboundLocalError" in warnings[0].data["message"]
    assert [line.text for line in log.logs if line.stream == "stderr" and line.zone == 0] == [
        "[robocon] " + warnings[0].data["message"]]


def test_focal_lengths_are_the_librarys_not_the_cameras(simulate):
    tuned = """
        import robot
        import robot.vision as vision
        vision.usbcamera_focal_lengths[(640, 480)] = (231.5, 231.5)
        R = robot.Robot(use_usb_camera=True)
        print([round(m.dist, 4) for m in R.see()])
    """
    plain = """
        import robot
        import robot.vision
        R = robot.Robot(use_usb_camera=True)
        print(robot.vision.usbcamera_focal_lengths[(640, 480)], [round(m.dist, 4) for m in R.see()])
    """
    robots = "".join(f'[[robots]]\nprogram = "{p}"\n{EXACT}' for p in ("tuned.py", "plain.py"))
    log, _ = simulate({"tuned.py": tuned, "plain.py": plain}, duration=2, robots=robots)
    # Robot 1 keeps the 2019 table and sees 53 in front of its zone at 1.0584 m (as robot 0 sees 48).
    # Robot 0 halved its focal length: the camera sees the same picture, but libkoki, told
    # f = 231.5, works out the marker half as far ahead (a squarely facing marker's depth is
    # f x width / pixels) and as far below as before (pixels x depth / f): 1.2 x (0.87 / 2, 0.145)
    # = (0.522, 0.174) -> 0.5502 m.
    assert prints(log, 1) == ["(463, 463) [1.0584]"]
    assert prints(log, 0) == ["[0.5502]"]
    (_, r0), (_, r1) = see_records(log)
    assert r0["camera"]["fx"] == 463 and r1["camera"]["fx"] == 463    # the camera's own optics


# A turn the way the 2019 Blockly blocks wrote it: the sign of the bearing as `t / abs(t)`.
BLOCKLY_TURN = """
    import robot
    R = robot.Robot()
    power = 20
    for m in R.see():
        if m.info.marker_type == robot.MARKER_TOKEN:
            t = m.rot_y
            R.motors[1] = power * t / abs(t)
            R.motors[2] = -power * t / abs(t)
            print(m.info.code, "turning")
"""


def test_a_blockly_turn_never_divides_by_zero(simulate):
    # Every zone's robot starts squarely facing a gold token (zone 0: 48 at (-1.625, 0); 53, 42
    # and 47 for the others). With a true geometry and an exact start, zone 0's bearing came out
    # exactly 0.0 and the Blockly sign divided by zero; put down by hand and seen through the
    # 2019 camera's wobbling corners, every robot gets a bearing with a sign, and turns.
    four = "".join(f'[[robots]]\nprogram = "turn.py"\nzone = {z}\n' for z in range(4))
    log, _ = simulate({"turn.py": BLOCKLY_TURN}, duration=2, robots=four)
    assert [r["status"] for r in log.result.to_json()["robots"]] == ["finished"] * 4
    assert [prints(log, z) for z in range(4)] == [["48 turning"], ["53 turning"], ["42 turning"], ["47 turning"]]
    for zone in range(4):
        # The turn, then the stop when the program ends.
        powers = [e.data["value"] for e in events(log, "motor", zone)]
        assert powers[2:] == [0.0, 0.0] and abs(powers[0]) == 20.0 and powers[1] == -powers[0]
