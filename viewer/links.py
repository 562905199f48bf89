"""Links from the viewer's panels back to the timeline: a time in a list, the event strip and the
score plot can be clicked to go to that moment.

viser's HTML panels are static markup and its plots report no clicks, so the page gets one small
script (sent once, with viser's own RunJavascriptMessage, the way viser ships plotly.js). It turns a
click on an element with `data-seek="SECONDS"`, on the event strip or on the score plot into a
value typed into the "Go to (s)" field of the Timeline folder, which the server then acts on like
any other control. No match-file content ever reaches the script: every text shown is escaped by
the panels, and the only values it reads are the numbers the panels wrote.
"""

from __future__ import annotations

from robocon.formats import text as html  # html.escape: markup escaped and bidi overrides neutralised

from robocon.formats.units import NS

GOTO_LABEL = "Go to (s)"
PLOT_TITLE = "Score over time"
STRIP_ATTRIBUTE = "data-robocon-strip"

SCRIPT = r"""
(() => {
  if (window.__roboconLinks) return;
  const GOTO = %(goto)s, PLOT = %(plot)s, STRIP = %(strip)s;
  function gotoInput() {
    const label = document.evaluate("//*[normalize-space(text())=" + JSON.stringify(GOTO) + "]", document,
                                    null, XPathResult.FIRST_ORDERED_NODE_TYPE, null).singleNodeValue;
    for (let el = label; el; el = el.parentElement) {
      const input = el.querySelector("input");
      if (input) return input;
    }
    return null;
  }
  let flip = false;
  function seek(seconds) {
    const input = gotoInput();
    if (!input || !isFinite(seconds)) return;
    // Microseconds, as the panels write them (a print or a divergence is then hit exactly); a
    // trailing space on every other click makes each click a change, even to the same time.
    flip = !flip;
    const setter = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
    setter.call(input, seconds.toFixed(6) + (flip ? " " : ""));
    input.dispatchEvent(new Event("input", {bubbles: true}));
  }
  function range() {
    const strip = document.querySelector("[" + STRIP + "]");
    return strip ? [parseFloat(strip.dataset.lo), parseFloat(strip.dataset.hi)] : null;
  }
  function fromStrip(strip, event) {
    const box = strip.getBoundingClientRect();
    const lo = parseFloat(strip.dataset.lo), hi = parseFloat(strip.dataset.hi);
    let t = lo + (event.clientX - box.left) / box.width * (hi - lo);
    // Snap to the nearest mark within 6 pixels.
    let best = 6 * (hi - lo) / box.width;
    for (const mark of strip.querySelectorAll("[data-t]")) {
      const d = Math.abs(parseFloat(mark.dataset.t) - t);
      if (d < best) { best = d; t = parseFloat(mark.dataset.t); }
    }
    return t;
  }
  document.addEventListener("click", (event) => {
    const target = event.target instanceof Element ? event.target : null;
    if (!target) return;
    const link = target.closest("[data-seek]");
    if (link) { event.preventDefault(); seek(parseFloat(link.dataset.seek)); return; }
    const strip = target.closest("[" + STRIP + "]");
    if (strip) { seek(fromStrip(strip, event)); return; }
    const plot = target.closest(".uplot");
    const title = plot && plot.querySelector(".u-title");
    if (!plot || !title || !title.textContent.startsWith(PLOT)) return;
    const over = plot.querySelector(".u-over"), span = range();
    if (!over || !span) return;
    const box = over.getBoundingClientRect();
    if (event.clientX < box.left || event.clientX > box.right) return;
    seek(span[0] + (event.clientX - box.left) / box.width * (span[1] - span[0]));
  }, true);
  window.__roboconLinks = {seek};
})();
""" % {"goto": repr(GOTO_LABEL), "plot": repr(PLOT_TITLE), "strip": repr(STRIP_ATTRIBUTE)}


def seek_link(t_ns: int, text: str | None = None) -> str:
    """HTML of a clickable time: "93.25 s" (or `text`, escaped) that goes to t when clicked."""
    label = f"{t_ns / NS:.2f} s" if text is None else text
    return (f"<span data-seek='{t_ns / NS:.6f}' role='link' title='go to {t_ns / NS:.3f} s' "
            f"style='color:#1c7ed6;cursor:pointer'>{html.escape(label)}</span>")


def parse_goto(text: str) -> float | None:
    """Seconds typed (or clicked) into the Go-to field: "93.25", "93.25 s", "1:33.25"; None if it
    is not a time."""
    text = text.strip().lower().removesuffix("s").strip()
    if not text:
        return None
    try:
        if ":" in text:
            minutes, seconds = text.split(":", 1)
            value = 60 * int(minutes) + float(seconds)
        else:
            value = float(text)
    except ValueError:
        return None
    return value if value == value and abs(value) != float("inf") else None
