/* story.js: the exported page's story of the match, as the live viewer tells it: the event strip
   under the time slider and the score-over-time plot under it (a click on either seeks), the
   latest score changes with their causes under the scoreboard, and a banner with the winner (or
   the tie) when the match is over. What it draws is computed by export.py (data.story: the
   strip's bars from panels.strip_bars, the plot's range, the score changes' words); this file
   only draws it and looks it up by time. Text is written with textContent, never as markup. */
"use strict";
window.RC = window.RC || {};
(function (RC) {

const $ = (id) => document.getElementById(id);
const PLOT_H = 100;  // the plot's viewBox height (its width is 1000, as the strip's)
const SNAP_PX = 6;  // a click on the strip goes to a mark this close (as the live viewer's links.py)

/** An SVG element in the namespace of `parent` (an <svg> the page's markup holds). */
function svg(parent, tag, attrs) {
  const node = document.createElementNS(parent.namespaceURI, tag);
  for (const [k, v] of Object.entries(attrs || {})) node.setAttribute(k, String(v));
  return node;
}

/** Round, readable steps for a score axis from lo to hi: at most about four. */
function axisTicks(lo, hi) {
  const span = Math.max(hi - lo, 1);
  const step = [1, 2, 5, 10, 20, 25, 50, 100, 200, 500, 1000].find((s) => span / s <= 4) || Math.ceil(span / 4);
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi; v += step) out.push(v);
  return out;
}

class Story {
  constructor(player) {
    this.player = player;
    const m = player.match, d = m.data.story;
    this.d = d;
    this.lo = d.strip.lo;
    this.hi = d.strip.hi;
    this.eventTimes = d.score_events.map((e) => e[0]);
    this.keys = {};
    this.buildStrip();
    this.buildPlot(m);
  }

  /** Seconds of match time at a page x over an element spanning [lo, hi]. */
  timeAt(node, clientX) {
    const box = node.getBoundingClientRect();
    const u = Math.min(Math.max((clientX - box.left) / Math.max(box.width, 1), 0), 1);
    return this.lo + u * (this.hi - this.lo);
  }

  go(t) {
    this.player.pause();
    this.player.seek(Math.round(t));
  }

  // -- the event strip ---------------------------------------------------------------------------

  buildStrip() {
    const d = this.d.strip, strip = $("strip");
    strip.setAttribute("viewBox", `0 0 1000 ${d.height}`);
    strip.style.height = `${d.height}px`;
    $("strip-rows").replaceChildren(...d.rows.map((name) => {
      const row = document.createElement("div");
      row.style.height = row.style.lineHeight = `${d.row + d.gap}px`;
      row.textContent = name;
      return row;
    }));
    strip.addEventListener("click", (e) => {
      // The nearest mark within SNAP_PX, or the time under the pointer.
      let t = this.timeAt(strip, e.clientX);
      let best = SNAP_PX * (this.hi - this.lo) / Math.max(strip.getBoundingClientRect().width, 1);
      for (const bar of this.shownBars) {
        const dt = Math.abs(bar[6] - t);
        if (dt < best) { best = dt; t = bar[6]; }
      }
      this.go(t);
    });
  }

  /** Draw the bars of robot `zone` (null: all), the kinds other than `kind` dimmed (null: none). */
  drawStrip(zone, kind) {
    const d = this.d.strip, strip = $("strip");
    const bars = d.bars[zone === null ? "all" : String(zone)] || [];
    this.shownBars = bars;
    const kinds = this.player.match.data.kinds;
    const groups = kinds.map((name, r) => {
      const g = svg(strip, "g", { opacity: kind !== null && kind !== name ? 0.25 : 1, "data-kind": name });
      g.append(svg(strip, "rect", { x: 0, y: r * (d.row + d.gap), width: 1000, height: d.row, fill: "#f1f3f5" }));
      return g;
    });
    for (const [row, x, y, w, h, colour, t, title] of bars) {
      const rect = svg(strip, "rect", { x, y, width: w, height: h, fill: colour, "data-t": (t / this.player.match.second).toFixed(6) });
      if (title) {
        const tip = svg(strip, "title");
        tip.textContent = title;
        rect.append(tip);
      }
      groups[row].append(rect);
    }
    // Where two matches part: a red bar across every row.
    const other = this.player.match.data.other;
    if (other && other.divergence !== null) {
      const x = (other.divergence - this.lo) / (this.hi - this.lo) * 1000;
      const mark = svg(strip, "rect", { class: "divergence", x: (x - 3).toFixed(1), y: 0, width: 6, height: d.height,
        fill: "#e03131", "data-t": (other.divergence / this.player.match.second).toFixed(6) });
      const tip = svg(strip, "title");
      tip.textContent = other.divergence_title;
      mark.append(tip);
      groups.push(mark);
      this.shownBars = [...bars, [null, 0, 0, 0, 0, "", other.divergence, ""]];
    }
    strip.replaceChildren(...groups);
  }

  // -- the score plot ------------------------------------------------------------------------------

  buildPlot(m) {
    const plot = $("plot"), [ylo, yhi] = this.d.plot.y_range;
    plot.setAttribute("viewBox", `0 0 1000 ${PLOT_H}`);
    const X = (t) => ((t - this.lo) / (this.hi - this.lo) * 1000).toFixed(2);
    const Y = (v) => ((yhi - v) / (yhi - ylo) * PLOT_H).toFixed(2);
    const parts = [];
    const ticks = axisTicks(Math.ceil(ylo), Math.floor(yhi));
    for (const v of ticks) {
      parts.push(svg(plot, "line", { x1: 0, x2: 1000, y1: Y(v), y2: Y(v), stroke: v === 0 ? "#ced4da" : "#f1f3f5",
        "vector-effect": "non-scaling-stroke" }));
    }
    // Each team's score as steps: flat until a sample, then up (or down) to its value.
    const { times, values, teams } = m.data.scores;
    teams.forEach(({ team, name, colour }, i) => {
      let v = 0, points = [`${X(this.lo)},${Y(0)}`];
      times.forEach((t, k) => {
        if (values[k][i] === v) return;
        points.push(`${X(t)},${Y(v)}`, `${X(t)},${Y(values[k][i])}`);
        v = values[k][i];
      });
      points.push(`${X(this.hi)},${Y(v)}`);
      const line = svg(plot, "polyline", { points: points.join(" "), fill: "none", stroke: colour, "stroke-width": 2,
        "vector-effect": "non-scaling-stroke", "data-team": team });
      const tip = svg(plot, "title");
      tip.textContent = `team ${name}`;
      line.append(tip);
      parts.push(line);
    });
    this.cursor = svg(plot, "line", { x1: 0, x2: 0, y1: 0, y2: PLOT_H, stroke: "#e03131", "stroke-width": 2,
      "vector-effect": "non-scaling-stroke", "shape-rendering": "crispEdges", class: "cursor" });
    parts.push(this.cursor);
    plot.replaceChildren(...parts);
    $("plot-axis").replaceChildren(...ticks.map((v) => {
      const label = document.createElement("span");
      label.style.top = `${(yhi - v) / (yhi - ylo) * 100}%`;
      label.textContent = String(v);
      return label;
    }));
    plot.addEventListener("click", (e) => this.go(this.timeAt(plot, e.clientX)));
  }

  // -- showing the state -------------------------------------------------------------------------

  render(m, s) {
    const keys = this.keys;
    const filter = `${s.eventZone}/${s.eventKind}`;
    if (keys.strip !== filter) {
      keys.strip = filter;
      this.drawStrip(s.eventZone, s.eventKind);
    }
    // The cursor moves when it would move by a tenth of a unit of the 1000 across.
    const x = (Math.min(Math.max((s.t - this.lo) / (this.hi - this.lo), 0), 1) * 1000).toFixed(1);
    if (keys.cursor !== x) {
      keys.cursor = x;
      this.cursor.setAttribute("x1", x);
      this.cursor.setAttribute("x2", x);
    }
    const n = RC.bisectRight(this.eventTimes, s.t);
    if (keys.recent !== n) {
      keys.recent = n;
      this.showRecent(m, n);
    }
    const over = m.nFrames > 0 && s.t >= m.end;
    if (keys.over !== over) {
      keys.over = over;
      $("banner").hidden = !over;
    }
  }

  /** The score changes before the n-th, the newest first, each with its time linked to its moment. */
  showRecent(m, n) {
    const events = this.d.score_events.slice(Math.max(0, n - this.d.recent), n).reverse();
    const rows = events.map(([t, , text]) => {
      const row = document.createElement("div"), link = document.createElement("span");
      link.className = "seek";
      link.setAttribute("role", "link");
      link.dataset.seek = (t / m.second).toFixed(6);
      link.title = `go to ${(t / m.second).toFixed(3)} s`;
      link.textContent = `${(t / m.second).toFixed(2)} s`;
      row.append(link, " ", text);
      return row;
    });
    if (!rows.length) {
      const none = document.createElement("div");
      none.className = "none";
      none.textContent = "no score change yet";
      rows.push(none);
    }
    $("recent").replaceChildren(...rows);
  }
}

RC.Story = Story;
})(window.RC);
