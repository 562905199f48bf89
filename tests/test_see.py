"""R.see() inside a match: latency, timestamps, the log record, and the robot's own tables."""

import pytest

from conftest import prints, see_records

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


def test_see_from_the_zone_start(simulate):
    # Zone 0's robot faces east from (-2.75, 0): its camera, 0.2 m up and 0.2 m ahead at x = -2.55,
    # sees fool's gold 48 at (-1.625, 0), whose -x face is at x = -1.68: 0.87 m ahead and 0.145 m
    # below the camera, so dist = hypot(0.87, 0.145) = 0.882 m, straight ahead.
    log, _ = simulate({"eye.py": """
        import robot
        R = robot.Robot()
        for m in R.see():
            print(m.info.code, m.info.marker_type, m.info.token_type, m.info.offset,
                  round(m.dist, 3), round(m.rot_y, 3), round(m.centre.polar.rot_x, 2))
    """}, duration=1)
    assert prints(log, 0) == ["48 token fools-gold 16 0.882 0.0 -9.46"]
    (_, record), = see_records(log)
    assert record["camera"]["position"] == pytest.approx([-2.55, 0.0, 0.2])
    assert [(s["code"], s["face"], s["world"]) for s in record["seen"]] == [(48, "-x", [-1.68, 0.0, 0.055])]
    reasons = {r["reason"] for r in record["rejected"]}
    assert reasons <= {"outside image", "occluded", "too small", "blurred"} and "too small" in reasons


def test_invalid_resolution(simulate):
    log, _ = simulate({"eye.py": """
        import robot
        R = robot.Robot()
        for res in [(100, 100), "hd", None, [640, 480]]:
            try:
                print(len(R.see(res=res)) >= 0)
            except ValueError as e:
                print(e)
    """}, duration=3)
    assert prints(log, 0) == ["Invalid resolution: (100, 100)", "Invalid resolution: hd",
                              "Invalid resolution: None", "True"]


def test_focal_lengths_are_per_robot(simulate):
    tuned = """
        import robot
        import robot.vision as vision
        vision.usbcamera_focal_lengths[(640, 480)] = (231.5, 231.5)
        R = robot.Robot(use_usb_camera=True)
        print([round(m.dist, 2) for m in R.see()])
    """
    plain = """
        import robot
        import robot.vision
        R = robot.Robot(use_usb_camera=True)
        print(robot.vision.usbcamera_focal_lengths[(640, 480)], [round(m.dist, 2) for m in R.see()])
    """
    log, _ = simulate({"tuned.py": tuned, "plain.py": plain}, duration=2)
    # Robot 1 keeps the 2019 table and sees 53 in front of its zone at 0.88 m (as robot 0 sees 48).
    # Robot 0 halved its focal length: 48's black body (0.0833 m at 0.87 m) is 463 * 0.0833 / 0.87
    # = 44 px with the real table but 22 px with its own, under min_pixels 40: not seen.
    assert prints(log, 1) == ["(463, 463) [0.88]"]
    assert prints(log, 0) == ["[]"]
    (_, r0), (_, r1) = see_records(log)
    assert r0["camera"]["fx"] == 231.5 and r1["camera"]["fx"] == 463
