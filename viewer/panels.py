"""What the viewer's panels offer and show, without viser: shared by the live viewer (app.py) and
the exported page (export.py), so that both have the same speeds, event kinds, console styles and
the same final-result table.
"""

from __future__ import annotations

from robocon.formats import text as html  # html.escape: markup escaped and bidi overrides neutralised

from robocon.formats.units import NS, team_name

from . import geometry as G
from .links import seek_link
from .model import MatchView, ScoreEvent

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


def swatch(team: int) -> str:
    """A small square in a team's colour."""
    return (f"<span style='display:inline-block;width:10px;height:10px;background:{css_rgb(G.team_colour(team))};"
            "border-radius:2px'></span>")


def score_html(v: MatchView, scores: dict[int, int], recent: list[ScoreEvent]) -> str:
    """The live scoreboard: every team (number and colour), its robot's program and score, then the
    latest score changes with why, each linked to its moment."""
    programs = {r.zone: r.program or "" for r in v.robots}
    rows = []
    for team in sorted(scores):
        rows.append(f"<tr><td style='white-space:nowrap'>{swatch(team)} {html.escape(team_name(team))}</td>"
                    f"<td style='color:#666'>{html.escape(programs.get(team, '-'))}</td>"
                    f"<td style='text-align:right;font-weight:bold;font-size:1.15em'>{scores[team]}</td></tr>")
    parts = ["<table style='width:100%;border-collapse:collapse'>" + "".join(rows) + "</table>"]
    if recent:
        parts.append("<div style='margin-top:4px;font-size:0.8em;line-height:1.35'>")
        parts += [f"<div>{seek_link(e.t_ns)} {html.escape(e.text)}</div>" for e in recent]
        parts.append("</div>")
    return "".join(parts)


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
