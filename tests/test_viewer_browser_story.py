"""The viewer's story of a match in a real headless Chromium (Debian's /usr/bin/chromium, Playwright).

On the hand-made 10 s match of test_viewer (prints at 20 us, 1 s and 2 s, a crash at 3 s, team 2's
point at 0.5 s and team 0's five at 1 s), at a laptop's 1366x768:
- the event strip under the slider holds the six bars the match's marks make, and a click on robot
  1's print goes to 2 s; a click on the score plot at 3/4 of its width goes to 7.5 s, and the plot's
  red cursor is drawn there;
- at the end a banner says "Match over: 0 yellow wins with 5", and it, the scoreboard and the final
  result are on screen without scrolling, at 1366x768 and 1920x1080 (screenshots not blank);
- robot 0's camera view shows the camera's whole 4:3 image in a canvas of another shape: its
  frame where the image's edges fall and a dark shade beyond them.
With two matches (test_viewer's match b: robot 0 faster after 1.5 s, robot 1 printing another
line), the strip's red divergence mark and the "Jump to divergence" button both go to 1.515625 s,
the Differences panel says what differs there and at the cursor, b's consoles have tabs of their
own, and b's robot 0 is drawn as a ghost where b has it.
Skipped only when /usr/bin/chromium is absent.
"""

from __future__ import annotations

import math

import imageio.v3 as iio
import numpy as np
import pytest

from test_viewer import SEC, STEP, write_match
from test_viewer_browser import (ARGS, CHROMIUM, box_diff, new_page, png, project, pytestmark, served,  # noqa: F401
                                 serving, settled_screenshot, wait_for)

FINAL = "Match over: 0 yellow wins with 5"


def in_view(page, locator) -> bool:
    """Whether an element lies wholly inside the viewport (no scrolling needed to see it)."""
    box = locator.bounding_box()
    size = page.viewport_size
    return (box is not None and box["width"] > 0 and box["height"] > 0 and box["x"] >= 0 and box["y"] >= 0
            and box["x"] + box["width"] <= size["width"] + 1 and box["y"] + box["height"] <= size["height"] + 1)


def region(shot, box, inset=0):
    x, y = int(box["x"]) + inset, int(box["y"]) + inset
    return shot[y:y + int(box["height"]) - 2 * inset, x:x + int(box["width"]) - 2 * inset]


def not_blank(pixels) -> bool:
    return pixels.size > 0 and pixels.std() > 10 and len(np.unique(pixels.reshape(-1, 3), axis=0)) > 20


def framed(pixels):
    """Where pixels are of the robot-camera view's cyan frame (G.FRAME_COLOUR), blended as a thin
    line is with what lies under it: far more green and blue than red, unlike floor, sky or shade."""
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return (g - r > 50) & (b - r > 50)


def largest_canvas(page):
    return max((c.bounding_box() for c in page.locator("canvas").all()), key=lambda b: b["width"] * b["height"])


def test_timeline_strip_plot_end_banner_and_camera_frame(served, tmp_path):
    from playwright.sync_api import sync_playwright

    from robocon.viewer import geometry as G

    url, app = served
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            page = new_page(browser, 1366, 768)
            page.goto(url)
            client = wait_for(lambda: next(iter(app.server.get_clients().values()), None), what="a client")
            page.get_by_text("Time (s)", exact=True).first.wait_for()

            # The event strip: 3 print bars (robot 0 at 20 us and 1 s, robot 1 at 2 s), the error
            # bar at 3 s, 2 score bars (0.5 s, 1 s): a bar per robot's lane per run of marks.
            bars = page.locator("[data-robocon-strip] rect[data-t]")
            wait_for(lambda: bars.count() == 6, what="the event strip's six bars")
            assert sorted(float(b.get_attribute("data-t")) for b in bars.all()) == [0.00002, 0.5, 1.0, 1.0, 2.0, 3.0]
            assert page.locator(".robocon-banner").filter(visible=True).count() == 0  # not over yet
            robot1 = page.locator("[data-robocon-strip] rect[data-t='2.000000']")
            box = robot1.bounding_box()
            assert box["width"] >= 2, box  # a lone mark is wide enough to see and to hit
            page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
            wait_for(lambda: app.cursor == 2 * SEC, what="a click on the strip to go to robot 1's print")

            # The score plot: a click at 3/4 of its drawing area goes to 7.5 s of 10 s.
            plot = page.locator(".uplot").filter(has_text="Score over time")
            over = plot.locator(".u-over")
            over.wait_for()
            plot.scroll_into_view_if_needed()
            ob = over.bounding_box()
            page.mouse.click(ob["x"] + 0.75 * ob["width"], ob["y"] + ob["height"] / 2)
            wait_for(lambda: abs(app.cursor - 7.5 * SEC) < 0.05 * SEC, what="a click on the plot to seek")
            # The page draws the plot's red cursor at that moment (the "now" series, #e03131).
            page.mouse.move(5, 5)  # uPlot's own hover crosshair away from the plot
            ob = over.bounding_box()

            def red_column():
                shot = png(page.screenshot())
                area = region(shot, ob)
                red = (np.abs(area - np.array([224, 49, 49])).sum(axis=2) < 60)
                cols = np.flatnonzero(red.sum(axis=0) > 0.5 * area.shape[0])
                return float(cols.mean()) if len(cols) else None

            x = wait_for(lambda: red_column(), what="the plot's red cursor")
            assert abs(x - 0.75 * ob["width"]) < 4, (x, ob)

            # The end: a banner with the winner; it, the scoreboard and the final result in sight.
            canvas = largest_canvas(page)
            page.mouse.click(canvas["x"] + canvas["width"] / 2, canvas["y"] + 40)  # focus the scene
            page.keyboard.press("End")
            wait_for(lambda: app.cursor == 10 * SEC, what="End")
            banner = page.locator(".robocon-banner")
            banner.filter(visible=True).first.wait_for()
            assert banner.inner_text().splitlines()[0] == FINAL
            for width, height in ((1366, 768), (1920, 1080)):
                page.set_viewport_size({"width": width, "height": height})
                wait_for(lambda: in_view(page, banner), what=f"the banner in sight at {width}x{height}")
                board = page.get_by_text("3 blue", exact=True).first
                final = page.get_by_text("status: complete, recorded until 10 s").first
                wait_for(lambda: in_view(page, board) and in_view(page, final),
                         what=f"the scoreboard and the final result in sight at {width}x{height}")
                shot = settled_screenshot(page)
                assert shot.shape[:2] == (height, width)
                assert not_blank(region(shot, largest_canvas(page))), f"blank scene at {width}x{height}"
                table = board.locator("xpath=ancestor::table[1]").bounding_box()
                assert not_blank(region(shot, table)), f"blank scoreboard at {width}x{height}"
                assert not_blank(region(shot, banner.bounding_box())), f"blank banner at {width}x{height}"

            # Robot 0's camera: the whole 4:3 image in a canvas of another shape, framed.
            page.set_viewport_size({"width": 1366, "height": 768})
            page.keyboard.press("Home")
            wait_for(lambda: app.cursor == 0, what="Home")
            page.get_by_label("Camera", exact=True).click()  # viser's dropdown: a Mantine combobox
            page.get_by_role("option", name="robot 0's camera", exact=True).click()
            wait_for(lambda: app._camera_mode == ("robot", 0), what="robot 0's camera chosen")
            seen = {}

            def fitted():
                """The canvas once the browser's camera has the field of view that shows the whole
                image at the shape the browser reports. (It reports its drawing buffer's shape:
                viser lowers the pixel ratio when frames are slow, to 0.75 here under load, and
                the buffer's whole pixels then differ from the canvas's shape by up to 0.3 %.)"""
                box = largest_canvas(page)
                shape = box["width"] / box["height"]
                fov, reported = client.camera.fov, client.camera.aspect
                seen.update(canvas=box, fov=fov, reported=reported)
                return (abs(fov - G.camera_view_fov(G.DEFAULT_INTRINSICS, reported)) < 1e-4
                        and abs(reported - shape) < 0.01 * shape and box)

            try:
                canvas = wait_for(fitted, what="the camera view's field of view")
            except AssertionError as e:
                raise AssertionError(f"{e}: {seen}") from None
            aspect = canvas["width"] / canvas["height"]
            want = G.camera_view_fov(G.DEFAULT_INTRINSICS, aspect)
            intr = G.DEFAULT_INTRINSICS
            # Where the image's edges fall in the canvas: its half-size over the canvas's, by tangents.
            tan_v = math.tan(want / 2)
            half_w = (intr.width / 2 / intr.fx) / (tan_v * aspect) * canvas["width"] / 2
            half_h = (intr.height / 2 / intr.fy) / tan_v * canvas["height"] / 2
            assert min(canvas["width"] / 2 - half_w, canvas["height"] / 2 - half_h) < 2  # one side fits exactly
            cx, cy = canvas["x"] + canvas["width"] / 2, canvas["y"] + canvas["height"] / 2
            shot = settled_screenshot(page)
            iio.imwrite(tmp_path / "camera.png", shot.astype(np.uint8))  # to look at when this fails
            inside = shot[int(cy - 0.8 * half_h):int(cy + 0.8 * half_h), int(cx - 0.8 * half_w):int(cx + 0.8 * half_w)]
            assert not_blank(inside) and inside.mean() > 60, "the image itself is not shown"
            # The shade beyond the image's longer margin, and the frame on its edge.
            if canvas["width"] / 2 - half_w > canvas["height"] / 2 - half_h:  # bands left and right
                beyond = shot[int(cy - half_h):int(cy + half_h), int(canvas["x"]) + 2:int(cx - half_w) - 4]
                edge = shot[int(cy - 0.5 * half_h):int(cy + 0.5 * half_h), int(cx - half_w) - 3:int(cx - half_w) + 4]
                framed_share = framed(edge).any(axis=1).mean()
            else:  # bands above and below
                # (below: notices may cover the canvas's top)
                bottom = int(canvas["y"] + canvas["height"])
                beyond = shot[int(cy + half_h) + 4:bottom - 2, int(cx - half_w):int(cx + half_w)]
                edge = shot[int(cy + half_h) - 4:int(cy + half_h) + 3, int(cx - 0.5 * half_w):int(cx + 0.5 * half_w)]
                framed_share = framed(edge).any(axis=0).mean()
            # (the median: the axes gizmo sits in a corner)
            assert beyond.size and np.median(beyond) < 50, ("no shade beyond the image", np.median(beyond))
            assert framed_share > 0.9, ("no frame on the image's edge", framed_share)
        finally:
            browser.close()


@pytest.fixture
def served_pair(tmp_path, monkeypatch):
    """(url, app) of serve() playing match a with match b (test_viewer's variant), port 0."""
    a = write_match(tmp_path / "a.mcap", seconds=10)
    b = write_match(tmp_path / "b.mcap", seconds=10, variant=True)
    yield from serving(monkeypatch, a, other=b)


def test_two_matches_divergence_mark_jump_differences_and_ghosts(served_pair):
    from playwright.sync_api import sync_playwright

    url, app = served_pair
    parted = 97 * STEP  # robot 0's first differing step
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            page = new_page(browser, 1366, 768)
            page.goto(url)
            client = wait_for(lambda: next(iter(app.server.get_clients().values()), None), what="a client")
            jump = page.get_by_role("button", name="Jump to divergence")
            jump.wait_for()
            page.get_by_text("a: a.mcap \u00b7 b: b.mcap", exact=True).wait_for()

            # The red mark on the strip, at 1.515625 s of 10 s; a click on it goes there.
            mark = page.locator("[data-robocon-strip] rect.divergence")
            box = mark.bounding_box()
            strip = page.locator("[data-robocon-strip]").bounding_box()
            assert abs(box["x"] + box["width"] / 2 - (strip["x"] + 0.1515625 * strip["width"])) < 2, (box, strip)
            page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
            wait_for(lambda: app.cursor == parted, what="a click on the divergence mark")

            # Elsewhere, then the button: back to where they part.
            app.seek(9 * SEC)
            page.get_by_text("At 9.00 s", exact=True).wait_for()
            # At 9 s robot 0 is at x 1.6 in a and 2.35 in b: 0.75 m apart; nothing else is.
            page.get_by_text("robot 0 is 0.75 m apart", exact=True).wait_for()
            assert page.get_by_text("First divergence at").filter(visible=True).count() == 1
            board = page.get_by_text("3 blue", exact=True).first
            wait_for(lambda: board.is_visible(), what="the scoreboard")

            # b's robot 0 is drawn as a ghost at (2.35, 0): not the floor's colour there.
            canvas = max((c.bounding_box() for c in page.locator("canvas").all()),
                         key=lambda c: c["width"] * c["height"])
            wait_for(lambda: abs(client.camera.aspect - canvas["width"] / canvas["height"]) < 0.02
                     and client.camera.position[2] > 2, what="the overview camera")
            shot = settled_screenshot(page)
            cam = client.camera
            ghost = project(cam, (2.35, 0.0, 0.15), canvas)
            floor = project(cam, (2.35, -1.2, 0.0), canvas)
            x, y = ghost
            fx, fy = floor
            patch, bare = shot[y - 6:y + 6, x - 6:x + 6], shot[fy - 6:fy + 6, fx - 6:fx + 6]
            assert float(np.abs(patch.mean(axis=(0, 1)) - bare.mean(axis=(0, 1))).max()) > 15, "no ghost"

            jump.click()
            wait_for(lambda: app.cursor == parted, what="Jump to divergence")
            page.get_by_text("At 1.52 s", exact=True).wait_for()

            # Match b's consoles have tabs of their own: robot 1 said something else there.
            app.seek(3 * SEC)
            page.get_by_role("tab", name="Robot 1 \u00b7 b").click()
            page.get_by_text("robot one there").filter(visible=True).first.wait_for()
            page.get_by_role("tab", name="Robot 1 \u00b7 a").click()
            page.get_by_text("robot one here").filter(visible=True).first.wait_for()
        finally:
            browser.close()
