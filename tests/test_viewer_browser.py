"""The viewer in a real headless Chromium (Debian's /usr/bin/chromium, driven by Playwright).

It starts serve() on port 0, loads the page, checks that it connects and renders (a screenshot
that is not blank, the GUI controls in the DOM), and that scrubbing with the mouse on the time
slider changes what is shown where the robots are (and not where nothing moves). It also drives
the keyboard shortcuts. Skipped only when /usr/bin/chromium is absent.
"""

from __future__ import annotations

import io
import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from test_viewer import SEC, robot_poses, write_match

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless=new", "--no-sandbox", "--enable-unsafe-swiftshader", "--disable-gpu", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"{CHROMIUM} is not installed")

# Every wait is for a condition, never a fixed sleep; the limit is generous because a software-
# rendering Chromium on a loaded shared machine can take a minute to draw a page. A wait that
# runs out still fails, naming what it waited for.
WAIT_S = 120.0


def new_page(browser, width, height):
    """A page of `width` x `height` whose Playwright waits all allow WAIT_S."""
    page = browser.new_page(viewport={"width": width, "height": height})
    page.set_default_timeout(WAIT_S * 1000)
    return page


def wait_for(predicate, timeout=WAIT_S, what="condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def png(data: bytes) -> np.ndarray:
    import imageio.v3 as iio

    return np.asarray(iio.imread(io.BytesIO(data)))[..., :3].astype(np.int16)


def settled_screenshot(page, previous=None, tries=20):
    """A screenshot once two in a row are the same (the renderer has caught up)."""
    shot = png(page.screenshot())
    for _ in range(tries):
        page.wait_for_timeout(250)
        again = png(page.screenshot())
        if np.array_equal(again, shot):
            return again
        shot = again
    return shot


def project(camera, point, canvas_box):
    """Page pixel (x, y) of a world point seen by a viser client camera (OpenCV convention:
    camera x right, y down, z forward)."""
    w, x, y, z = np.asarray(camera.wxyz, np.float64)
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    pc = rot.T @ (np.asarray(point, np.float64) - np.asarray(camera.position, np.float64))
    f = (camera.image_height / 2) / math.tan(camera.fov / 2)
    u = camera.image_width / 2 + f * pc[0] / pc[2]
    v = camera.image_height / 2 + f * pc[1] / pc[2]
    return int(round(canvas_box["x"] + u * canvas_box["width"] / camera.image_width)), \
        int(round(canvas_box["y"] + v * canvas_box["height"] / camera.image_height))


def box_diff(a, b, centre, half=14):
    x, y = centre
    return float(np.abs(a[y - half:y + half, x - half:x + half] - b[y - half:y + half, x - half:x + half]).mean())


def serving(monkeypatch, path, **serve_kwargs):
    """Run serve(path, port=0, **serve_kwargs) in a thread: yield (url, app) once it is ready,
    then stop it (a generator for the fixtures to `yield from`)."""
    from robocon.viewer import server as viewer_server

    apps = []
    original = viewer_server.ViewerApp

    def capture(*args, **kwargs):
        apps.append(original(*args, **kwargs))
        return apps[-1]

    monkeypatch.setattr(viewer_server, "ViewerApp", capture)
    urls, stop = [], threading.Event()
    thread = threading.Thread(target=viewer_server.serve, args=(path,),
                              kwargs=dict(port=0, ready=urls.append, stop=stop, **serve_kwargs), daemon=True)
    thread.start()
    wait_for(lambda: urls, what="the server to be ready")
    yield urls[0], apps[0]
    stop.set()
    thread.join(timeout=10)
    assert not thread.is_alive()


@pytest.fixture
def served(tmp_path, monkeypatch):
    """(url, app) of serve() running a 10 s hand-made match on port 0 in a thread."""
    yield from serving(monkeypatch, write_match(tmp_path / "match.mcap", seconds=10))


def test_page_connects_renders_and_scrubbing_changes_the_robots(served):
    from playwright.sync_api import sync_playwright

    url, app = served
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            page = new_page(browser, 1280, 800)
            page.goto(url)
            client = wait_for(lambda: next(iter(app.server.get_clients().values()), None), what="a client")
            # The GUI controls are in the page.
            for text in ("Time (s)", "Speed", "Loop", "Vision beams", "Robot 0", "Robot 1", "3 blue", "match.mcap"):
                page.get_by_text(text, exact=True).first.wait_for()
            assert page.get_by_role("button", name="Play").count() == 1
            assert page.get_by_role("button", name="+1 frame").count() == 1
            assert page.get_by_role("button", name="next \u25b6").count() == 1
            assert page.get_by_text("hello").filter(visible=True).count() == 0  # printed at 20 us; the cursor is at 0
            canvas = max((c.bounding_box() for c in page.locator("canvas").all()),
                         key=lambda b: b["width"] * b["height"])
            assert canvas["width"] > 300 and canvas["height"] > 300
            # The overview camera has been fitted to this canvas.
            wait_for(lambda: abs(client.camera.aspect - canvas["width"] / canvas["height"]) < 0.02
                     and client.camera.position[2] > 2, what="the overview camera")
            first = settled_screenshot(page)
            x0, y0 = int(canvas["x"]), int(canvas["y"])
            region = first[y0:y0 + int(canvas["height"]), x0:x0 + int(canvas["width"])]
            assert region.std() > 10 and len(np.unique(region.reshape(-1, 3), axis=0)) > 50, "blank canvas"

            # Scrub: click the slider track at 90 % of its length (t = 9 s of 10 s).
            track = page.locator(".mantine-Slider-root").first.bounding_box()
            page.mouse.click(track["x"] + 0.9 * track["width"], track["y"] + track["height"] / 2)
            wait_for(lambda: abs(app.cursor - 9 * SEC) < 0.3 * SEC, what="the slider to seek")
            page.get_by_text("hello").filter(visible=True).first.wait_for()  # robot 0's console
            second = settled_screenshot(page)

            cam = client.camera
            t1 = app.cursor
            moved = []
            for t in (0, t1):
                for b in (0, 1):  # both robots, before and after
                    x, y, _ = robot_poses(t)[b]
                    moved.append(project(cam, (x, y, 0.15), canvas))
            for centre in moved:
                assert box_diff(first, second, centre) > 20, (centre, moved)
            # Where nothing moves (empty floor over 2 m from both robots' paths), nothing changed.
            for still in ((-1.5, -2.0, 0.0), (2.2, 2.2, 0.0)):
                assert box_diff(first, second, project(cam, still, canvas), half=8) < 3

            # Keyboard shortcuts go through the browser to the server.
            page.mouse.click(canvas["x"] + canvas["width"] / 2, canvas["y"] + 40)  # focus the scene
            page.keyboard.press("Home")
            wait_for(lambda: app.cursor == 0, what="Home")
            page.keyboard.press("ArrowRight")
            wait_for(lambda: app.cursor == 15_625_000, what="one frame on")
            page.keyboard.press("Shift+ArrowRight")
            wait_for(lambda: app.cursor == 15_625_000 + SEC, what="one second on")
            page.keyboard.press("N")  # next event: robot 1 prints at 2 s
            wait_for(lambda: app.cursor == 2 * SEC, what="the next event")
            page.keyboard.press("End")
            wait_for(lambda: app.cursor == 10 * SEC, what="End")
            page.get_by_text("crashed at 3.000 s: ZeroDivisionError at bot0.py:9: division by zero").first.wait_for()
        finally:
            browser.close()
