"""Benchmark: the viewer on one 180 s four-robot match and on two (issue 12 targets in brackets).

    python benchmarks/bench_viewer.py [A B] [--seeks 300] [--frames 400] [--diffs 3] [--browser]

Measured in one run, one match and two side by side (each figure also as a ratio to its target,
and two matches' as a ratio to one's, since the machines are shared and noisy):
- time to ready [< 1 s]: from calling serve() to its ready(url) callback: reading the file(s),
  indexing, comparing the two, starting viser and building the scene and the GUI (imports not
  included; they are reported on their own line);
- seek to a random time [median and p95 < 20 ms]: ViewerApp.seek, server side;
- server cost per frame at 16x [< 2 ms with one match, < 4 ms with two]: one playback tick (1/30 s
  of wall time at 16x, about 34 physics steps further on) with every scene and GUI update sent;
  in wall time, and in CPU time of the whole process (every thread: viser's event loop too), which
  a loaded machine's waits for a core do not inflate;
- `robocon diff A B` [< 1 s]: the command as a user runs it, a new process each time (its
  interpreter start and imports included), and the same comparison in this process.

Without A and B it records the bundled demo match (a) and the demo with prospector.py's
PUSH_STEP 0.7 m made 0.6 m (b, "the next version of the program") into a temporary folder
first. With --browser a headless Chromium (/usr/bin/chromium) is connected while measuring, so
that the server also has a client to send to.
"""

from __future__ import annotations

import argparse
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

T0 = time.perf_counter()
from robocon.formats.units import NS  # noqa: E402
from robocon.viewer import server as viewer_server  # noqa: E402  (viser and the viewer)

IMPORT_S = time.perf_counter() - T0


def demo_files(folder: Path) -> tuple[Path, Path]:
    """Record the demo match and the demo with one constant of its program changed (the engine
    is used here only, never by the viewer)."""
    from robocon import examples
    from robocon.engine.config import load_match
    from robocon.engine.match import run_match

    source = Path(examples.path("demo.toml")).parent
    out = []
    for name, push_step in (("a", None), ("b", "0.6")):
        work = folder / name
        work.mkdir()
        for f in list(source.glob("*.py")) + [source / "demo.toml"]:
            shutil.copy(f, work / f.name)
        if push_step is not None:
            program = work / "prospector.py"
            text = program.read_text()
            assert "PUSH_STEP = 0.7 " in text, "prospector.py has no PUSH_STEP = 0.7 to change"
            program.write_text(text.replace("PUSH_STEP = 0.7 ", f"PUSH_STEP = {push_step} "))
        run_match(load_match(work / "demo.toml"), folder / f"{name}.mcap")
        out.append(folder / f"{name}.mcap")
    return out[0], out[1]


def percentile(values, q):
    values = sorted(values)
    return values[min(len(values) - 1, int(round(q * (len(values) - 1))))]


def measure_viewer(a: Path, b: Path | None, seeks: list[int], frames: int, browser: bool) -> dict:
    """Time to ready, seeks and 16x frames of the viewer of a (with b when given)."""
    apps = []
    original = viewer_server.ViewerApp

    def capture(*args, **kwargs):
        app = original(*args, **kwargs)
        apps.append(app)
        return app

    viewer_server.ViewerApp = capture
    ready_at = []
    stop = threading.Event()
    start = time.perf_counter()
    thread = threading.Thread(target=viewer_server.serve, args=(a,),
                              kwargs=dict(port=0, ready=lambda url: ready_at.append((time.perf_counter(), url)),
                                          stop=stop, other=b), daemon=True)
    thread.start()
    while not ready_at:
        if not thread.is_alive():
            raise SystemExit("the viewer did not start")
        time.sleep(0.001)
    viewer_server.ViewerApp = original
    out = {"ready": ready_at[0][0] - start}
    app = apps[0]
    close_browser = _connect_browser(ready_at[0][1], app) if browser else None
    seek_ms = []
    for t in seeks:
        t0 = time.perf_counter()
        app.seek(t)
        seek_ms.append((time.perf_counter() - t0) * 1e3)
    out["seek"] = (statistics.median(seek_ms), percentile(seek_ms, 0.95))
    # Drive the playback ticks by hand: stop the playback thread, then play at 16x.
    app._stop.set()
    app._thread.join()
    view = app.view
    with app._lock:
        app.playing, app.speed, app.loop, app.cursor = True, 16.0, True, view.start_ns
    frame_ms, frame_cpu_ms = [], []
    for _ in range(frames):
        t0, c0 = time.perf_counter(), time.process_time()
        app.advance(1 / 30)
        frame_ms.append((time.perf_counter() - t0) * 1e3)
        frame_cpu_ms.append((time.process_time() - c0) * 1e3)
    out["frame"] = (statistics.median(frame_ms), percentile(frame_ms, 0.95))
    out["frame_cpu"] = (statistics.median(frame_cpu_ms), percentile(frame_cpu_ms, 0.95))
    out["messages"] = len(app.server._websock_server._broadcast_buffer.message_from_id)
    if close_browser is not None:
        close_browser()
    stop.set()
    thread.join()
    return out


def measure_diff(a: Path, b: Path, runs: int) -> dict:
    """`robocon diff a b` in new processes (median wall time), and in this process."""
    from robocon.formats.diff import first_divergence
    from robocon.formats.reader import read_match

    wall = []
    for _ in range(runs):
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "robocon", "diff", str(a), str(b)], capture_output=True, text=True)
        wall.append(time.perf_counter() - t0)
        if proc.returncode not in (0, 1):
            raise SystemExit(f"robocon diff failed ({proc.returncode}): {proc.stderr.strip()}")
    t0 = time.perf_counter()
    la, lb = read_match(a), read_match(b)
    t1 = time.perf_counter()
    div = first_divergence(la, lb)
    t2 = time.perf_counter()
    return {"cli": statistics.median(wall), "read": t1 - t0, "compare": t2 - t1, "div": div,
            "first": proc.stdout.splitlines()[:4]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="*", metavar="A B")
    parser.add_argument("--seeks", type=int, default=300)
    parser.add_argument("--frames", type=int, default=400)
    parser.add_argument("--diffs", type=int, default=3, help="runs of `robocon diff` (median)")
    parser.add_argument("--browser", action="store_true")
    args = parser.parse_args()
    if len(args.files) not in (0, 2):
        parser.error("give two match files, or none for the demo and its variant")

    with tempfile.TemporaryDirectory() as tmp:
        a, b = (Path(f) for f in args.files) if args.files else demo_files(Path(tmp))
        view = viewer_server.load_view(a)
        rng = random.Random(4)
        seeks = [rng.randrange(view.start_ns, view.end_ns + 1) for _ in range(args.seeks)]
        print(f"a: {a.name}, {view.n_frames} frames, {len(view.bodies)} bodies, {len(view.zones)} robots, "
              f"{view.end_ns / NS:g} s; b: {b.name}")
        print(f"import robocon.viewer.server: {IMPORT_S * 1e3:.0f} ms")
        one = measure_viewer(a, None, seeks, args.frames, args.browser)
        two = measure_viewer(a, b, seeks, args.frames, args.browser)
        diff = measure_diff(a, b, args.diffs)

    def row(what, x1, x2, target1, target2, unit="ms"):
        ratio = f"{x2 / x1:5.2f}x" if x1 else "   - "
        print(f"  {what:<28} {x1:9.2f} {unit} ({x1 / target1:4.2f} of {target1:g})   "
              f"{x2:9.2f} {unit} ({x2 / target2:4.2f} of {target2:g})   {ratio}")

    print(f"\n  {'':<28} {'one match':>27}   {'two matches':>27}   two/one")
    row("time to ready", one["ready"] * 1e3, two["ready"] * 1e3, 1000, 1000)
    row("seek, median", one["seek"][0], two["seek"][0], 20, 20)
    row("seek, p95", one["seek"][1], two["seek"][1], 20, 20)
    row("16x frame, median", one["frame"][0], two["frame"][0], 2, 4)
    row("16x frame, p95", one["frame"][1], two["frame"][1], 2, 4)
    row("16x frame CPU, median", one["frame_cpu"][0], two["frame_cpu"][0], 2, 4)
    row("16x frame CPU, p95", one["frame_cpu"][1], two["frame_cpu"][1], 2, 4)
    print(f"  viser persistent messages: {one['messages']} and {two['messages']}")
    print(f"\n  robocon diff a b (new process, median of {args.diffs}): {diff['cli'] * 1e3:.0f} ms "
          f"({diff['cli']:.2f} of the 1 s target); in this process: reading both "
          f"{diff['read'] * 1e3:.0f} ms + comparing {diff['compare'] * 1e3:.0f} ms")
    for line in diff["first"]:
        print(f"    | {line[:110]}")
    return 0


def _connect_browser(url: str, app):
    from playwright.sync_api import sync_playwright

    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path="/usr/bin/chromium", args=[
        "--headless=new", "--no-sandbox", "--enable-unsafe-swiftshader", "--disable-gpu", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"])
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.goto(url)
    deadline = time.monotonic() + 60
    while not app.server.get_clients() and time.monotonic() < deadline:
        time.sleep(0.05)
    print(f"browser connected: {bool(app.server.get_clients())}")

    def close():
        browser.close()
        pw.stop()

    return close


if __name__ == "__main__":
    sys.exit(main())
