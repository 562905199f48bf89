"""Two matches on one timeline (`robocon replay a.mcap b.mcap`): which bodies are the same in
both, how far apart they are at a time, and what the Differences panel says.

The first divergence itself is formats.diff's (the same words `robocon diff` prints); this module
only indexes it for playback. Match a's timeline is the one shown; b is drawn at the same times.
"""

from __future__ import annotations

import html
from dataclasses import dataclass

import numpy as np

from robocon.formats.diff import Divergence, first_divergence, seconds_text
from robocon.formats.records import BodyKind
from robocon.formats.units import NS, team_name

from .links import seek_link
from .model import MatchView, outcome_text

APART_LINES = 5          # bodies named as the furthest apart at the cursor
APART_MIN_M = 1e-4       # closer than this is "the same place" (bodies that have not parted are exactly so)


def body_name(kind: str, ident: int) -> str:
    return f"robot {ident}" if kind == BodyKind.ROBOT else f"token {ident}"


@dataclass
class MatchPair:
    """Match a (the one whose timeline is shown) and match b, compared."""

    a: MatchView
    b: MatchView
    names: tuple[str, str]
    divergence: Divergence

    @classmethod
    def of(cls, a: MatchView, b: MatchView, names: tuple[str, str] = ("a", "b")) -> MatchPair:
        pair = cls(a, b, names, first_divergence(a.log, b.log))
        pair._index()
        return pair

    def _index(self) -> None:
        keys_b = {(body.kind, body.ident): j for j, body in enumerate(self.b.bodies)}
        self.common = [(i, keys_b[(body.kind, body.ident)]) for i, body in enumerate(self.a.bodies)
                       if (body.kind, body.ident) in keys_b]
        self._ia = np.array([i for i, _ in self.common], np.int64)
        self._ib = np.array([j for _, j in self.common], np.int64)
        self._names = [body_name(self.a.bodies[i].kind, self.a.bodies[i].ident) for i, _ in self.common]

    @property
    def divergence_ns(self) -> int | None:
        return self.divergence.t_ns

    def apart_at(self, t_ns: int) -> list[tuple[str, float]]:
        """(body, metres) of the bodies in both matches, furthest apart first at t, those at
        least APART_MIN_M apart."""
        if not len(self._ia) or not self.a.n_frames or not self.b.n_frames:
            return []
        pa = self.a.poses[self.a.frame_at(t_ns)][self._ia, :2].astype(np.float64)
        pb = self.b.poses[self.b.frame_at(t_ns)][self._ib, :2].astype(np.float64)
        gap = np.hypot(pa[:, 0] - pb[:, 0], pa[:, 1] - pb[:, 1])
        gap = np.where(np.isnan(gap), -1.0, gap)
        order = np.argsort(-gap, kind="stable")
        return [(self._names[k], float(gap[k])) for k in order.tolist() if gap[k] >= APART_MIN_M]

    def summary_text(self) -> str:
        """One line: where they part, or that they play the same."""
        d = self.divergence
        if d.same:
            return "they play the same match"
        return f"they part at {seconds_text(d.t_ns)}"


def differences_html(pair: MatchPair, t_ns: int) -> str:
    """The Differences panel: the files, how their inputs differ, the first divergence (a link to
    it) and what differs there (divergence_html), then what differs at the cursor: the bodies
    furthest apart and the scores (at_cursor_lines), and how each match ended."""
    lines = "".join(f"<div>{html.escape(text)}</div>" for text in at_cursor_lines(pair, t_ns))
    return (divergence_html(pair) + f"<div style='margin-top:8px;font-weight:bold'>At {t_ns / NS:.2f} s</div>"
            f"<div style='font-size:0.85em'>{lines}</div>" + ending_html(pair))


def at_cursor_lines(pair: MatchPair, t_ns: int) -> list[str]:
    """What differs at t, a line each: the bodies furthest apart (or that every body is in the
    same place), then each team whose score differs (or that the scores are the same)."""
    apart = pair.apart_at(t_ns)
    lines = [f"{name} is {_metres(m)} apart" for name, m in apart[:APART_LINES]]
    if len(apart) > APART_LINES:
        lines.append(f"and {len(apart) - APART_LINES} more bodies")
    if not apart:
        lines.append("every body is in the same place in both")
    sa, sb = pair.a.score_at(t_ns), pair.b.score_at(t_ns)
    differ = [team for team in sorted(sa) if sa[team] != sb.get(team)]
    lines += [f"{team_name(team)}: {sa[team]} in a, {sb.get(team)} in b" for team in differ]
    if not differ:
        lines.append("the scores are the same")
    return lines


def ending_html(pair: MatchPair) -> str:
    """How each match ended, if both have a result."""
    fa, fb = pair.a.final, pair.b.final
    if fa is None or fb is None:
        return ""
    return (f"<div style='font-size:0.85em;margin-top:8px'><b>In the end</b>: a: "
            f"{html.escape(outcome_text(fa.all_scores()))}; b: {html.escape(outcome_text(fb.all_scores()))}</div>")


def divergence_html(pair: MatchPair) -> str:
    """The Differences panel's head: the files, how their inputs differ, the first divergence (a
    link to it) and what differs there."""
    d = pair.divergence
    na, nb = (html.escape(n) for n in pair.names)
    parts = [f"<div style='font-size:0.85em;color:#495057'><b>a</b> = {na} &nbsp; <b>b</b> = {nb} "
             "(b drawn as ghosts)</div>"]
    if d.inputs:
        rows = "".join(f"<li>{html.escape(x.text)}</li>" for x in d.inputs[:4])
        more = f"<li>\u2026 and {len(d.inputs) - 4} more</li>" if len(d.inputs) > 4 else ""
        parts.append(f"<div style='margin-top:4px;font-size:0.85em'>Their inputs differ:<ul style='margin:2px 0;"
                     f"padding-left:18px'>{rows}{more}</ul></div>")
    if d.same:
        parts.append("<div style='margin-top:6px;font-weight:bold;color:#2f9e44'>They play the same match: no pose, "
                     "print, event, see(), score or state hash differs.</div>")
    else:
        head = (f"<div class='robocon-divergence' style='margin-top:6px;font-weight:bold;color:#c92a2a'>"
                f"First divergence at {seek_link(d.t_ns)}</div>")
        if d.hash_second is not None:
            head += (f"<div style='font-size:0.8em;color:#868e96'>the state hashes part in second {d.hash_second} "
                     f"({d.hash_second - 1}-{d.hash_second} s)</div>")
        rows = "".join(f"<div style='margin-top:2px'>{seek_link(x.t_ns)} {html.escape(x.text)}</div>" for x in d.here)
        later = (f"<div style='color:#868e96;margin-top:2px'>and {len(d.later)} more differences later</div>"
                 if d.later else "")
        parts.append(head + f"<div style='font-size:0.8em;line-height:1.35'>{rows}{later}</div>")
    return "".join(parts)


def _metres(m: float) -> str:
    if m < 0.01:
        return f"{m * 1000:.1f} mm"
    return f"{m * 1000:.0f} mm" if m < 0.1 else f"{m:.2f} m"


def divergence_title(pair: MatchPair) -> str:
    """The event strip's tooltip on the divergence mark."""
    d = pair.divergence
    if d.same:
        return ""
    first = d.here[0].text if d.here else ""
    return f"{seconds_text(d.t_ns)}: a and b part: {first}"
