"""The exported demo in Firefox too (Debian's firefox-esr on a virtual X display, xvfb-run), driven
over WebDriver BiDi, the protocol Firefox itself speaks (Playwright drives only its own Firefox
build). It opens the page from file:// in a fresh profile with the network off, waits for it,
checks that WebGL drew the arena (no "cannot be drawn" message, a canvas that is not blank),
seeks, and checks the scores and a console line at that time against MatchView, the event strip's
bars against the live viewer's (panels.strip_bars) and the end banner's winner. Skipped when
firefox-esr or xvfb-run is absent (.ci/run installs both).
"""

from __future__ import annotations

import asyncio
import base64
import io
import json
import os
import shutil
import socket
import subprocess
import time

import numpy as np
import pytest

from robocon.formats.reader import read_match
from robocon.viewer.export import export_file
from robocon.viewer import panels as P
from robocon.viewer.model import MatchView, outcome_text

FIREFOX, XVFB_RUN = shutil.which("firefox-esr"), shutil.which("xvfb-run")
pytestmark = pytest.mark.skipif(not (FIREFOX and XVFB_RUN), reason="firefox-esr or xvfb-run is not installed")
PREFS = """\
user_pref("network.proxy.type", 1);
user_pref("network.proxy.http", "127.0.0.1");
user_pref("network.proxy.http_port", 9);
user_pref("network.proxy.ssl", "127.0.0.1");
user_pref("network.proxy.ssl_port", 9);
user_pref("network.proxy.allow_hijacking_localhost", false);
user_pref("browser.shell.checkDefaultBrowser", false);
user_pref("datareporting.policy.dataSubmissionEnabled", false);
user_pref("toolkit.telemetry.reportingpolicy.firstRun", false);
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Bidi:
    """The few WebDriver BiDi commands this test needs, over one websocket."""

    def __init__(self, ws):
        self.ws, self.n, self.context = ws, 0, None

    async def command(self, method: str, params: dict) -> dict:
        self.n += 1
        await self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:
            msg = json.loads(await self.ws.recv())
            if msg.get("id") == self.n:
                if msg.get("type") == "error":
                    raise AssertionError(f"{method}: {msg.get('error')}: {msg.get('message')}")
                return msg["result"]

    async def value(self, expression: str):
        """The value of a JavaScript expression (a promise is awaited), as JSON."""
        result = await self.command("script.evaluate", {
            "expression": f"Promise.resolve({expression}).then((v) => JSON.stringify(v ?? null))",
            "target": {"context": self.context}, "awaitPromise": True})
        if result.get("type") == "exception":
            raise AssertionError(f"{expression}: {result['exceptionDetails'].get('text')}")
        return json.loads(result["result"]["value"])


async def drive(page_path, port: int, check):
    import websockets

    deadline = time.monotonic() + 60
    while True:
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}/session", max_size=None)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.3)
    async with ws:
        bidi = Bidi(ws)
        await bidi.command("session.new", {"capabilities": {}})
        bidi.context = (await bidi.command("browsingContext.getTree", {}))["contexts"][0]["context"]
        await bidi.command("browsingContext.setViewport",
                           {"context": bidi.context, "viewport": {"width": 1400, "height": 860}})
        await bidi.command("browsingContext.navigate",
                           {"context": bidi.context, "url": page_path.as_uri(), "wait": "complete"})
        await check(bidi)


def test_the_exported_demo_plays_in_firefox(demo_mcap, tmp_path):
    pytest.importorskip("websockets")
    import imageio.v3 as iio

    page_path = export_file(demo_mcap, tmp_path / "demo.html")
    view = MatchView(read_match(demo_mcap))
    profile = tmp_path / "profile"
    profile.mkdir()
    (profile / "user.js").write_text(PREFS)
    port = free_port()
    env = dict(os.environ, HOME=str(tmp_path), LIBGL_ALWAYS_SOFTWARE="1", MOZ_CRASHREPORTER_DISABLE="1")
    proc = subprocess.Popen([XVFB_RUN, "-a", "-s", "-screen 0 1400x900x24", FIREFOX, "--no-remote",
                             "--profile", str(profile), "--remote-debugging-port", str(port), "about:blank"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    line = next(c for c in view.console_lines(1) if c.stream == "stdout" and c.t_ns > 10 * 10**9)

    async def check(bidi):
        assert await bidi.value("window.robocon.ready.then(() => robocon.data.title)") == "demo.mcap"
        assert await bidi.value("document.getElementById('stage-message').textContent") == ""
        await bidi.value(f"robocon.seek({line.t_ns})")
        assert await bidi.value("robocon.state().scores") == [view.score_at(line.t_ns)[t] for t in range(4)]
        await bidi.value("document.querySelectorAll('#console-tabs button')[1].click()")
        await bidi.value("new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))")
        assert line.text in await bidi.value("document.getElementById('console').innerText")
        shot = await bidi.command("browsingContext.captureScreenshot", {"context": bidi.context})
        pixels = np.asarray(iio.imread(io.BytesIO(base64.b64decode(shot["data"]))))[..., :3].astype(np.int16)
        box = await bidi.value("(() => { const b = document.getElementById('scene').getBoundingClientRect();"
                               " return [b.left, b.top, b.width, b.height].map(Math.round); })()")
        x, y, w, h = box
        region = pixels[y:y + h, x:x + w]
        assert w > 500 and region.std() > 10 and len(np.unique(region.reshape(-1, 3), axis=0)) > 50, "blank canvas"
        bars = await bidi.value("[...document.querySelectorAll('#strip rect[data-t]')].map((r) => r.dataset.t).sort()")
        assert bars == sorted(f"{b.t_ns / 1e9:.6f}" for b in P.strip_bars(view, view.start_ns, view.end_ns))
        assert await bidi.value("document.getElementById('banner').hidden") is True
        await bidi.value(f"robocon.seek({view.end_ns})")
        banner = await bidi.value("document.getElementById('banner').innerText")
        assert banner.splitlines()[0] == f"Match over: {outcome_text(view.final.all_scores())}"

    try:
        asyncio.run(asyncio.wait_for(drive(page_path, port, check), timeout=240))
    finally:
        os.killpg(proc.pid, 15)
        proc.wait(timeout=30)
