"""Benchmark: the viewer on a 180 s four-robot match (issue 4 targets in brackets).

    python benchmarks/bench_viewer.py [FILE] [--seeks 500] [--frames 600] [--browser]

- time to ready [< 1 s]: from calling serve() to its ready(url) callback: reading the file,
  indexing it, starting viser and building the scene and the GUI (imports not included; they are
  reported on their own line);
- seek to a random time [median and p95 < 20 ms]: ViewerApp.seek, server side;
- server cost per frame at 16x with all bodies [< 2 ms]: one playback tick (1/30 s of wall
  time at 16x, about 34 physics steps further on) including every scene and GUI update sent.

Without FILE it records the bundled demo match (four robots, 180 s) into a temporary folder
first. With --browser a headless Chromium (/usr/bin/chromium) is connected while measuring, so
that the server also has a client to send to.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

T0 = time.perf_counter()
from robocon.formats.units import NS  # noqa: E402
from robocon.viewer import server as viewer_server  # noqa: E402  (viser and the viewer)

IMPORT_S = time.perf_counter() - T0


def demo_file(folder: Path) -> Path:
    """Record the demo match (the engine is used here only, never by the viewer)."""
    from robocon import examples
    from robocon.engine.config import load_match
    from robocon.engine.match import run_match

    out = folder / "demo.mcap"
    run_match(load_match(examples.path("demo.toml")), out)
    return out


def percentile(values, q):
    values = sorted(values)
    return values[min(len(values) - 1, int(round(q * (len(values) - 1))))]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?")
    parser.add_argument("--seeks", type=int, default=500)
    parser.add_argument("--frames", type=int, default=600)
    parser.add_argument("--browser", action="store_true")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(args.file) if args.file else demo_file(Path(tmp))
        apps = []
        original = viewer_server.ViewerApp

        def capture(*a, **k):
            app = original(*a, **k)
            apps.append(app)
            return app

        viewer_server.ViewerApp = capture
        ready_at = []
        stop = threading.Event()
        start = time.perf_counter()
        thread = threading.Thread(target=viewer_server.serve, args=(path,),
                                  kwargs=dict(port=0, ready=lambda url: ready_at.append((time.perf_counter(), url)),
                                              stop=stop), daemon=True)
        thread.start()
        while not ready_at:
            time.sleep(0.001)
        ready_s = ready_at[0][0] - start
        app = apps[0]
        view = app.view
        print(f"file: {path.name}, {view.n_frames} frames, {len(view.bodies)} bodies, "
              f"{len(view.zones)} robots, {view.end_ns / NS:g} s")
        print(f"import robocon.viewer.server: {IMPORT_S * 1e3:.0f} ms")
        print(f"time to ready: {ready_s * 1e3:.0f} ms  [target < 1000 ms]")

        browser = None
        if args.browser:
            browser = _connect_browser(ready_at[0][1], app)

        import random

        rng = random.Random(4)
        times = [rng.randrange(view.start_ns, view.end_ns + 1) for _ in range(args.seeks)]
        seek_ms = []
        for t in times:
            t0 = time.perf_counter()
            app.seek(t)
            seek_ms.append((time.perf_counter() - t0) * 1e3)
        print(f"seek to a random time: median {statistics.median(seek_ms):.2f} ms, "
              f"p95 {percentile(seek_ms, 0.95):.2f} ms, max {max(seek_ms):.2f} ms  [target < 20 ms]")

        # Drive the playback ticks by hand: stop the playback thread, then play at 16x.
        app._stop.set()
        app._thread.join()
        with app._lock:
            app.playing = True
            app.speed = 16.0
            app.loop = True
            app.cursor = view.start_ns
        frame_ms = []
        for _ in range(args.frames):
            t0 = time.perf_counter()
            app.advance(1 / 30)
            frame_ms.append((time.perf_counter() - t0) * 1e3)
        print(f"server cost per frame at 16x, all {len(view.bodies)} bodies: median "
              f"{statistics.median(frame_ms):.3f} ms, p95 {percentile(frame_ms, 0.95):.3f} ms  [target < 2 ms]")
        buffer = app.server._websock_server._broadcast_buffer
        print(f"viser persistent messages after the run: {len(buffer.message_from_id)}")
        if browser is not None:
            browser()
        stop.set()
        thread.join()
    return 0


def _connect_browser(url: str, app):
    from playwright.sync_api import sync_playwright

    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=[
        "--headless=new", "--no-sandbox", "--enable-unsafe-swiftshader", "--disable-gpu", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"])
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.goto(url)
    deadline = time.monotonic() + 30
    while not app.server.get_clients() and time.monotonic() < deadline:
        time.sleep(0.05)
    print(f"browser connected: {bool(app.server.get_clients())}")

    def close():
        browser.close()
        pw.stop()

    return close


if __name__ == "__main__":
    sys.exit(main())
