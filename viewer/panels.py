"""What the viewer's panels offer and show, without viser: shared by the live viewer (app.py) and
the exported page (export.py), so that both have the same speeds, event kinds, console styles and
the same final-result table.
"""

from __future__ import annotations

from dataclasses import dataclass

from robocon.formats import text as html  # html.escape: markup escaped and bidi overrides neutralised

import numpy as np

from robocon.formats.units import NS, TEAMS, team_name

from . import geometry as G
from .links import STRIP_ATTRIBUTE, seek_link
from .model import KINDS, MatchView, ScoreEvent, outcome_text, scores_text

SPEEDS = (0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
CONSOLE_LINES = 200  # the last lines of a robot's console shown at a time
RECENT_SCORE_EVENTS = 4  # score changes listed under the scoreboard
KIND_LABELS = {"any event": None, "print": "print", "see()": "see", "error": "error", "score change": "score"}
STREAM_STYLE = {
    "stdout": "color:#e6e6e6",
    "stderr": "color:#ffb86b",
    "traceback": "color:#ff6b6b",
    "status": "color:#9aa4b1;font-style:italic",
    "error": "color:#ff5252;font-weight:bold",
}


def speed_label(speed: float) -> str:
    return f"{speed:g}x"


def css_rgb(rgb) -> str:
    return "#%02x%02x%02x" % tuple(int(round(255 * c)) for c in rgb)


def seconds(t_ns: int) -> str:
    return f"{t_ns / NS:.3f}"


def notice_html(notice: str) -> str:
    """A notice about the file as a whole (cut off, aborted...), in a yellow box."""
    return ("<div class='notice' style='background:#fff3bf;border:1px solid #f08c00;border-radius:4px;"
            f"padding:4px 6px;margin-top:4px;color:#7a4100'>\u26a0 {html.escape(notice)}</div>")


# The event strip: a row per kind of mark, a lane per robot in each row, marks binned into
# STRIP_BINS columns (runs of neighbouring columns drawn as one bar), drawn in an SVG stretched to
# the width of the timeline. Its margins match the score plot's drawing area (PLOT_*), so a mark
# stands over the plot's moment.
STRIP_BINS = 500
STRIP_MIN_WIDTH = 12  # of the 1000 units across: a lone mark is about 3 px wide in the control panel
STRIP_ROW, STRIP_GAP = 10, 2
STRIP_TITLES = 150  # rows with more runs than this get no tooltips (a print flood)
STRIP_ROW_NAMES = {"print": "print", "see": "see()", "error": "error", "score": "score"}
PLOT_AXIS = 34          # px: the score plot's y axis, left of its drawing area
PLOT_PADDING = (6, 10, 0, 0)  # px: its top, right, bottom, left padding
NO_ZONE_COLOUR = "#868e96"


def _strip_runs(bins: np.ndarray) -> list[tuple[int, int, int]]:
    """(first bin, last bin, index of its first mark) of every run of neighbouring occupied bins;
    `bins` ascending."""
    if not len(bins):
        return []
    breaks = np.flatnonzero(np.diff(bins) > 1) + 1
    starts = np.concatenate([[0], breaks])
    ends = np.concatenate([breaks, [len(bins)]]) - 1
    return [(int(bins[a]), int(bins[b]), int(a)) for a, b in zip(starts.tolist(), ends.tolist())]


def _strip_bin(times: np.ndarray, lo_ns: int, span: int) -> np.ndarray:
    """The strip bin of each time (those outside [lo, hi] in the first or last)."""
    # In floats: a hostile file's times near 2**63 must not wrap around in int64.
    where = np.floor((np.asarray(times, dtype=np.float64) - float(lo_ns)) * STRIP_BINS / span)
    return np.clip(where, 0, STRIP_BINS - 1).astype(np.int64)


def _bin_starts(times: np.ndarray, lo_ns: int, span: int) -> np.ndarray:
    """For ascending `times`: where each strip bin's times begin, (STRIP_BINS + 1,) with len(times)
    last (bin b holds times[starts[b]:starts[b + 1]]). The bin only grows with the time, so each
    start is found by bisection: a flood's million marks cost twenty steps of STRIP_BINS, not a
    pass over them."""
    n = len(times)
    bins = np.arange(STRIP_BINS + 1)
    lo, hi = np.zeros(len(bins), np.int64), np.full(len(bins), n, np.int64)   # first index with bin >= b
    while (lo < hi).any():
        mid = (lo + hi) // 2
        below = (mid < n) & (_strip_bin(times[np.minimum(mid, n - 1)], lo_ns, span) < bins)
        lo, hi = np.where(below, mid + 1, lo), np.where(below, hi, mid)
    return lo


@dataclass(frozen=True)
class StripBar:
    """One bar of the event strip, in the strip's units (1000 across, STRIP_ROW per row): a run of
    neighbouring marks of one kind in one robot's lane, and the time and words of its first mark
    ("" for a row with too many bars to title)."""

    kind: str  # one of KINDS: the row
    x: float
    y: float
    width: float
    height: float
    colour: str
    t_ns: int
    title: str


STRIP_HEIGHT = len(KINDS) * (STRIP_ROW + STRIP_GAP) - STRIP_GAP


def strip_bars(v: MatchView, lo_ns: int, hi_ns: int, zone: int | None = None) -> list[StripBar]:
    """The event strip's bars over [lo, hi]: prints, see() calls, errors and score changes, each in
    its robot's (or team's) colour, a lane per robot in each row (one lane filling the row for the
    robot `zone`; None: all robots). What the live viewer's strip_html and the exported page draw."""
    span = max(int(hi_ns) - int(lo_ns), 1)
    unit = 1000 / STRIP_BINS
    lanes = [zone] if zone is not None else list(TEAMS)
    lane_h = STRIP_ROW / len(lanes)
    bars = []
    for r, name in enumerate(KINDS):
        y0 = r * (STRIP_ROW + STRIP_GAP)
        # The match's own marks (-1) have a lane only when all robots are shown.
        for lane, z in enumerate(lanes + ([-1] if zone is None else [])):
            times = v.mark_times(z, name)  # distinct, ascending: a flood's millions cost a pass, not a sort
            if not len(times):
                continue
            colour = css_rgb(G.team_colour(z)) if z >= 0 else NO_ZONE_COLOUR
            y, h = (y0, STRIP_ROW) if z < 0 else (y0 + lane * lane_h, lane_h)
            starts = _bin_starts(times, lo_ns, span)
            occupied = np.flatnonzero(starts[1:] > starts[:-1])
            runs = _strip_runs(occupied)
            # The first mark of each run: the first time in that run's first bin.
            first = starts[[a for a, _, _ in runs]].astype(np.int64)
            titled = len(runs) <= STRIP_TITLES
            for (a, b, _), k in zip(runs, first.tolist()):
                t = int(times[k])
                title = ""
                if titled:
                    texts = [m.text for m in v.marks_at(t, None if z < 0 else z, name)]
                    title = f"{seconds(t)} s: {texts[0] if texts else name}"
                bars.append(StripBar(name, a * unit, y, max((b - a + 1) * unit, STRIP_MIN_WIDTH), h, colour, t, title))
    return bars


def strip_html(v: MatchView, lo_ns: int, hi_ns: int, zone: int | None = None, kind: str | None = None,
               divergence_ns: int | None = None, divergence_text: str = "") -> str:
    """The event strip under the time slider (strip_bars) for the robot `zone` (None: all), the
    kinds other than `kind` dimmed (None: none). A click on it goes to the nearest mark
    (links.py); `divergence_ns` marks where two matches part."""
    span = max(int(hi_ns) - int(lo_ns), 1)
    height = STRIP_HEIGHT
    parts = [f"<svg {STRIP_ATTRIBUTE} data-lo='{lo_ns / NS:.6f}' data-hi='{hi_ns / NS:.6f}' viewBox='0 0 1000 {height}' "
             f"preserveAspectRatio='none' shape-rendering='crispEdges' "
             f"style='flex:1;height:{height + 6}px;cursor:pointer;display:block'>"]
    bars = strip_bars(v, lo_ns, hi_ns, zone)
    for r, name in enumerate(KINDS):
        y0 = r * (STRIP_ROW + STRIP_GAP)
        dim = kind is not None and kind != name
        parts.append(f"<g opacity='{0.25 if dim else 1}'><rect x='0' y='{y0}' width='1000' height='{STRIP_ROW}' "
                     "fill='#f1f3f5'/>")
        for bar in bars:
            if bar.kind == name:
                title = f"<title>{html.escape(bar.title)}</title>" if bar.title else ""
                parts.append(f"<rect x='{bar.x:.1f}' y='{bar.y:.2f}' width='{bar.width:.1f}' "
                             f"height='{bar.height:.2f}' fill='{bar.colour}' data-t='{bar.t_ns / NS:.6f}'>{title}</rect>")
        parts.append("</g>")
    if divergence_ns is not None:
        x = (int(divergence_ns) - int(lo_ns)) * 1000 / span
        parts.append(f"<rect class='divergence' x='{x - 3:.1f}' y='0' width='6' height='{height}' fill='#e03131' "
                     f"data-t='{divergence_ns / NS:.6f}'><title>{html.escape(divergence_text)}</title></rect>")
    parts.append("</svg>")
    labels = "".join(f"<div style='height:{STRIP_ROW + STRIP_GAP}px'>{STRIP_ROW_NAMES[k]}</div>" for k in KINDS)
    return (f"<div style='display:flex;align-items:flex-start;margin:0 calc(var(--mantine-spacing-xs) + 1px)'>"
            f"<div style='width:{PLOT_AXIS}px;font-size:8px;line-height:{STRIP_ROW + STRIP_GAP}px;color:#868e96;"
            f"text-align:right;padding-right:3px;box-sizing:border-box'>{labels}</div>"
            + "".join(parts) + f"<div style='width:{PLOT_PADDING[1]}px'></div></div>")


class ScorePlot:
    """The score over time of one or two matches as the score plot's arrays, with a cursor: a line
    from the bottom of the plot up to its top and back down at the current time (the cursor
    series runs along the plot's bottom edge elsewhere, where the axis hides it).

    Only the samples the drawing needs are kept: the first and the last, and those on either side
    of a change. The plot draws straight lines between its points, so the line is the same as
    through every sample (a score is sampled 4 times a second and changes a few dozen times a
    match), and the arrays sent whenever the cursor moves are a tenth of the size."""

    def __init__(self, views: list[MatchView]):
        series = [v.score_series() for v in views]
        times = np.unique(np.concatenate([t for t, _ in series]))
        columns = []
        for t, values in series:
            idx = np.searchsorted(t, times, "right") - 1
            column = np.where(idx[:, None] >= 0, values[np.maximum(idx, 0)], 0).astype(np.float64)
            columns += [column[:, team] for team in TEAMS]
        columns = np.stack(columns) if columns else np.zeros((0, len(times)))
        keep = np.zeros(len(times), bool)
        if len(times):
            keep[[0, -1]] = True
        changed = np.flatnonzero((np.diff(columns, axis=1) != 0).any(axis=0))  # between k and k + 1
        keep[changed] = keep[changed + 1] = True
        self.times, self.columns = times[keep], columns[:, keep]
        top = float(self.columns.max()) if self.columns.size else 0.0
        bottom = float(self.columns.min()) if self.columns.size else 0.0
        self.y_range = (min(bottom, 0.0) - 1.0, top + 1.0)
        # The first match's timeline (the one the slider and the event strip span).
        self.x_range = (float(views[0].start_ns) / NS, float(views[0].end_ns) / NS)

    def data(self, t_ns: int) -> tuple[np.ndarray, ...]:
        """(x seconds, a column per team per match, the cursor) with the cursor at t."""
        k = int(np.searchsorted(self.times, int(t_ns), "right"))
        x = np.concatenate([self.times[:k], [t_ns] * 3, self.times[k:]]).astype(np.float64) / NS
        at = self.columns[:, max(k - 1, 0)] if k else np.zeros(len(self.columns))
        cols = np.concatenate([self.columns[:, :k], np.repeat(at[:, None], 3, axis=1), self.columns[:, k:]], axis=1)
        lo, hi = self.y_range
        cursor = np.full(len(x), lo)
        cursor[k + 1] = hi
        return (x, *cols, cursor)


def swatch(team: int) -> str:
    """A small square in a team's colour."""
    return (f"<span style='display:inline-block;width:10px;height:10px;background:{css_rgb(G.team_colour(team))};"
            "border-radius:2px'></span>")


def score_html(v: MatchView, scores: dict[int, int], other: dict[int, int] | None = None) -> str:
    """The live scoreboard: every team (number and colour), its robot's program and score; with
    `other` (match b's scores at the same time) a column "b" beside a's, red where they differ."""
    programs = {r.zone: r.program or "" for r in v.robots}
    rows = []
    if other is not None:
        rows.append("<tr style='color:#868e96;font-size:0.8em'><td></td><td></td><td style='text-align:right'>a</td>"
                    "<td style='text-align:right'>b</td></tr>")
    for team in sorted(scores):
        cells = (f"<tr><td style='white-space:nowrap'>{swatch(team)} {html.escape(team_name(team))}</td>"
                 f"<td style='color:#666'>{html.escape(programs.get(team, '-'))}</td>"
                 f"<td style='text-align:right;font-weight:bold;font-size:1.15em'>{scores[team]}</td>")
        if other is not None:
            colour = "#c92a2a" if other.get(team) != scores[team] else "#868e96"
            cells += (f"<td style='text-align:right;font-weight:bold;font-size:1.15em;color:{colour};"
                      f"padding-left:8px'>{other.get(team, '-')}</td>")
        rows.append(cells + "</tr>")
    return "<table style='width:100%;border-collapse:collapse'>" + "".join(rows) + "</table>"


def recent_html(recent: list[ScoreEvent]) -> str:
    """The latest score changes, the newest first, with why, each linked to its moment."""
    if not recent:
        return "<div style='font-size:0.8em;color:#868e96'>no score change yet</div>"
    rows = "".join(f"<div>{seek_link(e.t_ns)} {html.escape(e.text)}</div>" for e in recent)
    return f"<div style='font-size:0.8em;line-height:1.35'>{rows}</div>"


def banner_html(v: MatchView, other: MatchView | None = None) -> str:
    """The end of the match: who won (or that it is a tie) and every team's score, in the
    winner's colour; for a file that ends early, where and why. With `other` (match b), a line
    for how b ended."""
    extra = ""
    if other is not None:
        b = other.final
        line = (f"b: {outcome_text(b.all_scores())} ({scores_text(b.all_scores())})" if b is not None
                else f"b: the file ends at {other.end_ns / NS:.2f} s without a result")
        extra = f"<div style='color:#495057;font-size:0.9em;margin-top:2px'>{html.escape(line)}</div>"
    result = v.final
    if result is None:
        return ("<div class='robocon-banner' style='background:#fff3bf;border:1px solid #f08c00;border-radius:6px;"
                f"padding:6px 8px;color:#7a4100'><b>The file ends at {v.end_ns / NS:.2f} s</b>: it holds no final "
                f"result.{extra}</div>")
    scores = result.all_scores()
    best = max(scores.values())
    winners = [team for team in sorted(scores) if scores[team] == best]
    colour = css_rgb(G.team_colour(winners[0])) if len(winners) == 1 else "#868e96"
    head = "Match over" if result.status == "complete" else f"Recording {result.status} at {result.recorded_until:g} s"
    if other is not None:
        head += " (a)"
    return (f"<div class='robocon-banner' style='border:2px solid {colour};border-left-width:8px;border-radius:6px;"
            "padding:6px 8px;background:#f8f9fa'>"
            f"<div style='font-weight:bold;font-size:1.1em'>{html.escape(head)}: "
            f"{html.escape(outcome_text(scores))}</div>"
            f"<div style='color:#495057;font-size:0.9em'>{html.escape(scores_text(scores))}</div>{extra}</div>")


def final_html(v: MatchView) -> str:
    """The file's final result: status, every team's score and the breakdown by token, each line
    linked to the moment it was earned."""
    result = v.final
    if result is None:
        return ("<div style='color:#c92a2a'>No final result in this file (it ends before the match "
                "was finished).</div>")
    scores = result.all_scores()
    parts = [f"<div style='color:#666'>status: {html.escape(str(result.status))}, "
             f"recorded until {float(result.recorded_until):g} s</div><table style='width:100%'>"]
    for team in sorted(scores):
        parts.append(f"<tr><td>{swatch(team)} team {html.escape(team_name(team))}</td>"
                     f"<td style='text-align:right'><b>{scores[team]}</b></td></tr>")
    parts.append("</table><div style='margin-top:4px;font-weight:bold'>Breakdown</div>"
                 "<table style='width:100%;font-size:0.85em'>")
    for line in v.final_lines():
        when = seek_link(line.earned_ns) if line.earned_ns is not None else ""
        parts.append(f"<tr><td style='white-space:nowrap;vertical-align:top'>{when}</td>"
                     f"<td>{html.escape(line.text)}</td></tr>")
    if not result.breakdown:
        parts.append("<tr><td style='color:#888'>nothing scored</td></tr>")
    parts.append("</table>")
    return "".join(parts)
