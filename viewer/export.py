"""export_html: a match as one self-contained HTML page that plays it offline (`robocon export`).

The page is the viewer without a server. Everything it shows is computed here, from the same
MatchView and geometry the live viewer uses: the arena's boxes, every box of every body and its
colour, each see()'s beams and rejection labels, the consoles, the score samples and changes with
their causes, the timeline's events and the event strip's bars, the final result and its banner.
A small WebGL player (the files in page/) draws and plays it in the browser: it only looks things
up by time, as MatchView does for the live viewer.

One file, nothing fetched: the player's scripts and styles are inlined; the data (JSON) and the
arrays (the poses of every body at every physics step, the instance table, the beams) are two
zlib streams in base64 that the browser inflates with its own DecompressionStream. No text from
the match file ever becomes markup: it travels in base64, the fragments rendered here are
HTML-escaped, and the player writes text with textContent. A robot that floods its output keeps
its first and last MAX_PRINTED_LINES / 2 lines in the page (a notice says what is left out), so
that the page stays small enough to send. The same match file gives the same bytes (sorted JSON
keys, fixed zlib level, no clock, no paths beyond the file's own name).
"""

from __future__ import annotations

import base64
import contextlib
from robocon.formats import text as html  # html.escape: markup escaped and bidi overrides neutralised
import json
import math
import os
import re
import tempfile
import zlib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

import robocon
from robocon.formats.loglines import STREAMS, LogLines
from robocon.formats.reader import MatchLog, read_match
from robocon.formats.records import BodyKind, Stream
from robocon.formats.summary import summarize
from robocon.formats.text import bidi_safe
from robocon.formats.units import NS, team_name

from . import geometry as G
from . import panels as P
from .compare import MatchPair, at_cursor_lines, divergence_html, divergence_title, ending_html
from .model import KINDS, MatchView

PAGE = Path(__file__).with_name("page")
SCRIPTS = ("gl.js", "timeline.js", "story.js", "player.js")  # inlined in this order
FORMAT = 1  # of the page's data, for scripts that read it (window.robocon.data.format)
ZLIB_LEVEL = 6  # level 9 is three times slower for 1 % less
MAX_PRINTED_LINES = 20_000  # a robot's printed lines (stdout, stderr) a page holds at most
# Overview camera fits are tabulated for these canvas aspects (width / height); the page
# interpolates between them.
OVERVIEW_ASPECTS = tuple(round(0.25 * 1.1 ** k, 4) for k in range(32))


@dataclass
class Blob:
    """Numpy arrays packed one after another (8-byte aligned), with a table of where each is."""

    parts: list[bytes] = field(default_factory=list)
    table: dict[str, dict] = field(default_factory=dict)
    size: int = 0

    _DTYPES = {"<f4": "f4", "<f8": "f8", "<i4": "i4", "|u1": "u1"}

    def add(self, name: str, array: np.ndarray) -> None:
        array = np.ascontiguousarray(array)
        code = self._DTYPES[array.dtype.str]
        self.table[name] = {"dtype": code, "offset": self.size, "shape": list(array.shape)}
        data = array.tobytes()
        pad = -len(data) % 8
        self.parts.append(data + b"\0" * pad)
        self.size += len(data) + pad

    def encoded(self) -> str:
        """The packed arrays, zlib-compressed and base64-encoded."""
        return _encoded(b"".join(self.parts))


def _encoded(data: bytes) -> str:
    return base64.b64encode(zlib.compress(data, ZLIB_LEVEL)).decode("ascii")


@dataclass(frozen=True)
class Gap:
    """Printed lines of one robot that a page leaves out: how many, from when to when (ns)."""

    zone: int
    count: int
    first_ns: int
    last_ns: int

    def text(self) -> str:
        return (f"robot {self.zone} printed {self.count + MAX_PRINTED_LINES:,} lines: this page leaves out "
                f"{self.count:,} of them, printed from {self.first_ns / NS:.3f} s to {self.last_ns / NS:.3f} s "
                "(robocon replay of the match file shows them all)")


def thin_logs(log: MatchLog, limit: int = MAX_PRINTED_LINES) -> tuple[MatchLog, list[Gap]]:
    """The log with at most `limit` printed lines per robot, its first and last limit / 2
    (tracebacks are always kept), and what was left out."""
    lines = LogLines.of(log.logs)
    keep = np.ones(len(lines), bool)
    gaps = []
    printed = lines.stream != STREAMS.index(Stream.TRACEBACK)
    for zone in np.unique(lines.zone).tolist():
        idx = np.flatnonzero(printed & (lines.zone == zone))
        if len(idx) > limit:
            cut = idx[limit // 2:len(idx) - limit // 2]
            keep[cut] = False
            gaps.append(Gap(zone, len(cut), int(lines.t_ns[cut[0]]), int(lines.t_ns[cut[-1]])))
    if not gaps:
        return log, []
    return replace(log, logs=list(lines.select(np.flatnonzero(keep)))), gaps


def _round(values, digits: int = 4) -> list:
    return [round(float(v), digits) for v in values]


def _yaw_of(wxyz: np.ndarray) -> np.ndarray:
    """Yaw (radians) of rotations about +z given as (N, 4) wxyz quaternions."""
    return 2.0 * np.arctan2(wxyz[:, 3].astype(np.float64), wxyz[:, 0].astype(np.float64))


# -- the scene ------------------------------------------------------------------------------


def _scene(view: MatchView, blob: Blob) -> dict:
    """The static boxes (arena, wall markers) and the body instances, as arrays in the blob."""
    arena = view.scene.arena
    boxes = G.arena_boxes(arena)
    codes, mpos, mwxyz, mscale = G.wall_marker_instances(arena)
    n_static = len(boxes) + len(mpos)
    offset = np.zeros((n_static, 4), np.float32)  # x, y, z centre, yaw
    scale = np.zeros((n_static, 3), np.float32)
    colour = np.zeros((n_static, 3), np.uint8)
    for k, box in enumerate(boxes):
        offset[k, :3], scale[k], colour[k] = box.position, box.size, box.colour
    m0 = len(boxes)
    offset[m0:, :3], offset[m0:, 3], scale[m0:] = mpos, _yaw_of(mwxyz), mscale
    colour[m0:] = G.wall_marker_colours(codes, frozenset())
    blob.add("static_offset", offset)
    blob.add("static_scale", scale)
    blob.add("static_colour", colour)

    inst = _instances(view, blob, "inst_")

    heights = G.label_anchor_heights(view.scene)
    bodies = [{"kind": b.kind, "ident": b.ident, "label_z": round(float(heights[i]), 4),
               "label": f"robot {b.ident}" if b.kind == BodyKind.ROBOT else str(b.ident)}
              for i, b in enumerate(view.bodies)]
    marker_labels = []
    for k in arena.wall_markers:
        c = np.asarray(k.centre, np.float64)
        n = np.array([float(k.normal[0]), float(k.normal[1]), 0.0])
        marker_labels.append({"text": str(k.code), "position": _round(c + 0.03 * n + (0, 0, 0.2))})
    size = float(arena.size)
    fits = []
    for aspect in OVERVIEW_ASPECTS:
        position, look_at = G.overview_camera(size, aspect, G.VIEW_FOV)
        fits.append([aspect, *_round(position, 5)])
    return {
        "arena_size": size,
        "bodies": bodies,
        "marker_codes": [int(c) for c in codes],
        "marker_first": m0,  # index of the first wall marker border among the static boxes
        "marker_labels": marker_labels,
        "halos": [[int(b), int(i), *_round(inst.halo_scale[b])] for b, i in sorted(inst.halo_of.items())],
        "colours": {"seen": P.css_rgb(G.SEEN_COLOUR), "rejected": P.css_rgb(G.REJECTED_COLOUR)},
        "camera": {"fov": G.VIEW_FOV, "overview": fits, "look_at": _round(look_at, 5),
                   "follow": dict(G.FOLLOW_CAMERA), "default_fov": G.vertical_fov(G.DEFAULT_INTRINSICS),
                   "default_image": list(G.DEFAULT_INTRINSICS)},
    }


def _instances(view: MatchView, blob: Blob, prefix: str) -> G.Instances:
    """Every box of every body (geometry.build_instances) as arrays named prefix + body, offset
    (x, y, z, yaw), scale, colour."""
    inst = G.build_instances(view.scene)
    offset = np.zeros((len(inst), 4), np.float32)
    offset[:, :3], offset[:, 3] = inst.offset, inst.yaw
    blob.add(prefix + "body", inst.body.astype(np.int32))
    blob.add(prefix + "offset", offset)
    blob.add(prefix + "scale", inst.scale)
    blob.add(prefix + "colour", inst.colour)
    return inst


def _poses(view: MatchView, blob: Blob, prefix: str = "") -> None:
    """Every body's pose at every physics step, body-major: poses[b, (x, y, theta), step]."""
    blob.add(prefix + "times", view.times.astype(np.float64))
    blob.add(prefix + "poses", np.asarray(view.poses, np.float32).reshape(view.n_frames, len(view.bodies), 3)
             .transpose(1, 2, 0))


# -- vision ---------------------------------------------------------------------------------


def _sees(view: MatchView, blob: Blob) -> list[dict]:
    """Each see() (in capture order): its robot, time, beams (a range of the segment arrays),
    rejection labels, what it saw (wall marker codes, token bodies) and its camera's vertical fov."""
    segments, colours, out = [], [], []
    for t, rec in zip(view.see_times.tolist(), view.sees):
        segs, cols = G.beam_segments([rec])
        out.append({
            "t": int(t), "zone": rec.zone, "segments": [sum(len(x) for x in segments), len(segs)],
            "labels": [["\n".join("\u2717 " + line for line in text.split("\n")), *_round(pos)]
                       for text, pos in G.rejected_labels([rec], view.bodies, view.min_pixels)],
            "codes": sorted({int(m["code"]) for m in rec.seen if m.get("body") is None}),
            "bodies": sorted({int(m["body"]) for m in rec.seen if m.get("body") is not None}),
            "fov": G.vertical_fov(rec.camera),
            "image": [int(rec.camera.width), int(rec.camera.height), float(rec.camera.fx), float(rec.camera.fy)],
        })
        segments.append(segs)
        colours.append(cols[:, 0, :])
    blob.add("beam_segments", np.concatenate(segments) if segments else np.zeros((0, 2, 3), np.float32))
    blob.add("beam_colours", np.concatenate(colours) if colours else np.zeros((0, 3), np.uint8))
    return out


# -- consoles, robots, scores, events -------------------------------------------------------


def _consoles(view: MatchView, gaps: list[Gap]) -> dict[str, list]:
    out = {str(z): [[c.t_ns, str(c.stream), c.text, c.where] for c in view.console_lines(z)] for z in view.zones}
    for gap in gaps:
        lines = out.setdefault(str(gap.zone), [])
        at = next((k for k, line in enumerate(lines) if line[0] > gap.first_ns), len(lines))
        lines.insert(at, [gap.first_ns, "status", f"\u2026 {gap.text()}", ""])
    return out


def _robots(view: MatchView) -> list[dict]:
    out = []
    for robot in view.robots:
        changes = []
        for t, state in view.robot_changes(robot.zone):
            traceback = state.error.traceback.rstrip() if state.error is not None else ""
            changes.append({"t": t, "status": str(state.status), "detail": state.detail, "traceback": traceback})
        out.append({"zone": robot.zone, "program": robot.program or "", "colour": P.css_rgb(G.team_colour(robot.zone)),
                    "camera": None if robot.camera is None else robot.camera.to_json(), "changes": changes})
    return out


def _scores(view: MatchView) -> dict:
    return {"times": view.score_times.tolist(), "values": view.score_values.tolist(),
            "teams": [{"team": team, "name": team_name(team), "colour": P.css_rgb(G.team_colour(team))}
                      for team in range(view.score_values.shape[1])]}


def _marks(view: MatchView) -> list[list]:
    return [[m.t_ns, -1 if m.zone is None else m.zone, m.kind, m.text] for m in view.marks()]


def _story(view: MatchView) -> dict:
    """What tells the story of the match beside the scene, as the live viewer has it: the event
    strip's bars for all robots and for each robot (panels.strip_bars), the score plot's ranges
    and the score changes with their causes ([t, team, text], in time order)."""
    lo, hi = view.start_ns, max(view.end_ns, view.start_ns + 1)

    def bars(zone):
        return [[KINDS.index(b.kind), round(b.x, 2), round(b.y, 2), round(b.width, 2), round(b.height, 2),
                 b.colour, b.t_ns, b.title] for b in P.strip_bars(view, lo, hi, zone)]

    return {
        "strip": {"lo": lo, "hi": hi, "height": P.STRIP_HEIGHT, "row": P.STRIP_ROW, "gap": P.STRIP_GAP,
                  "rows": [P.STRIP_ROW_NAMES[k] for k in KINDS],
                  "bars": {"all": bars(None), **{str(z): bars(z) for z in view.zones}}},
        "plot": {"y_range": list(P.ScorePlot([view]).y_range)},  # over the strip's time span
        "score_events": [[e.t_ns, e.team, e.text] for e in view.score_events],
        "recent": P.RECENT_SCORE_EVENTS,
    }


# -- the static parts of the page -----------------------------------------------------------


def _header_html(view: MatchView, title: str, gaps: list[Gap]) -> str:
    """The match's facts: file, length, seed, status, programs, and the notices about the file."""
    summary = summarize(view.log)
    if summary.get("complete", True):
        state = "complete"
    else:
        state = f"{summary.get('status', 'incomplete')} \u2014 recorded until {summary['recorded_until']:.2f} s"
    version = view.log.inputs.get("version")
    facts = [f"{summary['duration']:g} s match", f"seed {summary['seed']}", state]
    if version:
        facts.append(f"robocon {version}")
    parts = [f"<h1>{html.escape(title)}</h1><div class='facts'>"
             + " \u00b7 ".join(f"<span>{html.escape(f)}</span>" for f in facts) + "</div><div class='programs'>"]
    for robot in view.robots:
        colour = P.css_rgb(G.team_colour(robot.zone))
        parts.append(f"<span class='program'><span class='chip' style='background:{colour}'>"
                     f"</span>robot {robot.zone} \u00b7 {html.escape(robot.program or '')}</span>")
    parts.append("</div>")
    parts += [P.notice_html(n) for n in view.notices()]
    parts += [P.notice_html(gap.text()[0].upper() + gap.text()[1:] + ".") for gap in gaps]
    return "".join(parts)


# -- match b ----------------------------------------------------------------------------------

DIFFERENCES_STEPS = 16  # what differs at the cursor is tabulated every 16 physics steps of a (0.25 s)


def _other(pair: MatchPair, blob: Blob, gaps: list[Gap]) -> dict:
    """Match b, played on a's timeline: its poses and boxes (drawn as ghosts), consoles, robots
    and scores, where the two part, and what differs at every DIFFERENCES_STEPS-th step of a."""
    b = pair.b
    _poses(b, blob, "b_")
    _instances(b, blob, "b_inst_")
    at = pair.a.times[::DIFFERENCES_STEPS].tolist()
    return {
        "title": pair.names[1], "n_bodies": len(b.bodies), "start": b.start_ns, "end": b.end_ns,
        "consoles": _consoles(b, gaps), "robots": _robots(b), "scores": _scores(b),
        "divergence": pair.divergence_ns, "divergence_title": divergence_title(pair),
        "ghost_opacity": G.GHOST_OPACITY,
        "at": {"times": at, "lines": [at_cursor_lines(pair, t) for t in at]},
    }


def page_data(view: MatchView, title: str, gaps: list[Gap] = (), pair: MatchPair | None = None,
              other_gaps: list[Gap] = ()) -> tuple[dict, Blob]:
    """(the page's JSON data, its arrays) for a match; `gaps` are the printed lines left out; with
    `pair` (view as its a), match b too."""
    blob = Blob()
    _poses(view, blob)
    data = {
        "format": FORMAT,
        "title": title,
        "start": view.start_ns,
        "end": view.end_ns,
        "complete": bool(view.log.complete),
        "recorded_until": float(view.log.recorded_until),
        "second": NS,
        "scene": _scene(view, blob),
        "sees": _sees(view, blob),
        "robots": _robots(view),
        "consoles": _consoles(view, list(gaps)),
        "scores": _scores(view),
        "marks": _marks(view),
        "story": _story(view),
        "kinds": list(KINDS),
        "kind_labels": {label: kind for label, kind in P.KIND_LABELS.items()},
        "speeds": list(P.SPEEDS),
        "console_lines": P.CONSOLE_LINES,
        "stream_style": dict(P.STREAM_STYLE),
        "other": _other(pair, blob, list(other_gaps)) if pair is not None else None,
    }
    data["arrays"] = blob.table
    return data, blob


def _bidi_safe_texts(obj):
    """obj with every text in it bidi_safe: the player shows texts as they are (textContent)."""
    if isinstance(obj, str):
        return bidi_safe(obj)
    if isinstance(obj, dict):
        return {k: _bidi_safe_texts(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_bidi_safe_texts(v) for v in obj]
    return obj


def export_html(log: MatchLog, title: str, other: MatchLog | None = None, other_title: str = "b") -> str:
    """The whole page for a match file's log, titled `title` (the file's name); with `other`
    (match b, named `other_title`), both on the first's timeline, as `robocon replay A B` plays them."""
    log, gaps = thin_logs(log)
    view = MatchView(log)
    pair, other_gaps = None, []
    if other is not None:
        other, other_gaps = thin_logs(other)
        pair = MatchPair.of(view, MatchView(other), (title, other_title))
    data, blob = page_data(view, title, gaps, pair, other_gaps)
    # ASCII with escapes: a lone surrogate (undecodable output a program printed) stays exact.
    text = json.dumps(_bidi_safe_texts(data), sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    parts = {
        "title": html.escape(title),
        "generator": html.escape(f"robocon {robocon.__version__}"),
        "style": (PAGE / "page.css").read_text(encoding="utf-8"),
        "header": _header_html(view, title, gaps),
        "final": P.final_html(view),
        "banner": P.banner_html(view, pair.b if pair is not None else None),
        "differences": _differences_html(pair),
        "data": _encoded(text.encode("ascii")),
        "blob": blob.encoded(),
        "scripts": "\n".join((PAGE / name).read_text(encoding="utf-8") for name in SCRIPTS),
    }
    template = (PAGE / "page.html").read_text(encoding="utf-8")
    # One pass, so that nothing substituted is scanned for placeholders again.
    return re.sub(r"\{\{(\w+)\}\}", lambda m: parts[m.group(1)], template)


def _differences_html(pair: MatchPair | None) -> str:
    """The Differences section of a page of two matches (empty for one): compare.py's head, a
    place for what differs at the cursor (the player fills it in from data.other.at) and the end."""
    if pair is None:
        return ""
    button = "" if pair.divergence_ns is None else "<div class='row'><button id='jump-divergence'>Jump to divergence</button></div>"
    return (f"<section id='differences'><h2>Differences</h2>{button}{divergence_html(pair)}"
            "<div id='at-head' style='margin-top:8px;font-weight:bold'></div><div id='at-lines' style='font-size:0.85em'>"
            f"</div>{ending_html(pair)}</section>")


def default_output(path, other=None) -> Path:
    """Where `robocon export FILE [OTHER]` writes: FILE with its suffix replaced by .html, or
    FILE-vs-OTHER.html beside FILE."""
    path = Path(str(path))
    if other is None:
        return path.with_suffix(".html")
    return path.with_name(f"{path.stem}-vs-{Path(str(other)).stem}.html")


def export_file(path, output=None, other=None) -> Path:
    """Read the match file `path` (and `other`, match b) and write its page to `output` (default:
    default_output); MatchFileError (one line) if one cannot be read. The page is written beside
    its final name and renamed, so an older page of that name survives until the new one is whole."""
    log = read_match(path)
    other_log = read_match(other) if other is not None else None
    target = Path(str(output)) if output is not None else default_output(path, other)
    text = export_html(log, Path(str(path)).name, other_log, Path(str(other)).name if other is not None else "b")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".partial", dir=target.absolute().parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # as an ordinary new file (mkstemp makes it private)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return target
