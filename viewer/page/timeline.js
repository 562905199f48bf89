/* timeline.js: the exported match indexed by time, the page's counterpart of the live viewer's
   MatchView (viewer/model.py), with the same answers: which pose frame is shown at a time (the last
   physics step at or before it), the score, each robot's console and state, the see() records
   around a time, the next or previous event. Times are nanoseconds of match time (Numbers: exact
   up to 2^53 ns, 104 days). */
"use strict";
window.RC = window.RC || {};
(function (RC) {

/** The number of values in the sorted array `a` that are <= x (numpy's searchsorted "right"). */
function bisectRight(a, x) {
  let lo = 0, hi = a.length;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (a[mid] <= x) lo = mid + 1; else hi = mid;
  }
  return lo;
}

/** The number of values in the sorted array `a` that are < x (searchsorted "left"). */
function bisectLeft(a, x) {
  let lo = 0, hi = a.length;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (a[mid] < x) lo = mid + 1; else hi = mid;
  }
  return lo;
}

class Match {
  /** `data` is the page's JSON, `arrays` its typed arrays by name. */
  constructor(data, arrays) {
    this.data = data;
    this.arrays = arrays;
    this.times = arrays.times;
    this.poses = arrays.poses;  // [body][x, y, theta][frame]
    this.nFrames = this.times.length;
    this.nBodies = data.scene.bodies.length;
    this.start = data.start;
    this.end = data.end;
    this.second = data.second;
    this.zones = data.robots.map((r) => r.zone);
    this.consoleTimes = {};
    for (const [zone, lines] of Object.entries(data.consoles)) this.consoleTimes[zone] = lines.map((l) => l[0]);
    this.seeTimes = data.sees.map((s) => s.t);
    this.seesByZone = {};
    data.sees.forEach((s, i) => (this.seesByZone[s.zone] = this.seesByZone[s.zone] || []).push(i));
    this.seeTimesByZone = {};
    for (const [zone, idx] of Object.entries(this.seesByZone)) this.seeTimesByZone[zone] = idx.map((i) => this.seeTimes[i]);
    this.markTimes = data.marks.map((m) => m[0]);
    this.markCache = new Map();
  }

  // -- frames and stepping ---------------------------------------------------------------------

  clamp(t) { return Math.min(Math.max(Math.round(t), this.start), this.end); }

  frameAt(t) {
    if (!this.nFrames) return 0;
    return Math.min(Math.max(bisectRight(this.times, t) - 1, 0), this.nFrames - 1);
  }

  /** The cursor n frames on from t (n < 0 goes back); a cursor between two frames first snaps
      back to the frame it shows. */
  stepFrames(t, n) {
    if (!this.nFrames) return 0;
    const i = this.frameAt(t);
    if (n < 0 && this.times[i] < t) n += 1;
    return this.times[Math.min(Math.max(i + n, 0), this.nFrames - 1)];
  }

  stepSeconds(t, seconds) { return this.clamp(t + Math.round(seconds * this.second)); }

  /** [x, y, theta] of body b at frame f (NaN before the body first appears). */
  pose(b, f) {
    const n = this.nFrames, base = b * 3 * n;
    return [this.poses[base + f], this.poses[base + n + f], this.poses[base + 2 * n + f]];
  }

  // -- scores ----------------------------------------------------------------------------------

  /** Every team's score at t (the last sample at or before it; all 0 before the first). */
  scoreAt(t) {
    const k = bisectRight(this.data.scores.times, t) - 1;
    if (k < 0) return this.data.scores.teams.map(() => 0);
    return this.data.scores.values[k];
  }

  // -- consoles and robot state ------------------------------------------------------------------

  consoleCount(zone, t) {
    const times = this.consoleTimes[zone];
    return times ? bisectRight(times, t) : 0;
  }

  /** [the last `limit` console lines of robot `zone` at or before t, how many there are]. */
  console(zone, t, limit) {
    const n = this.consoleCount(zone, t);
    const lines = this.data.consoles[zone] || [];
    return [lines.slice(Math.max(0, n - limit), n), n];
  }

  /** {status, detail, traceback, t} of robot `zone` at t ("waiting" before the match starts). */
  robotState(zone, t) {
    const robot = this.data.robots.find((r) => r.zone === zone);
    let state = { status: "waiting", detail: "", traceback: "", t: null };
    for (const change of (robot ? robot.changes : [])) {
      if (change.t <= t) state = change; else break;
    }
    return state;
  }

  // -- vision records ----------------------------------------------------------------------------

  /** The robot's last see() captured at or before t and less than `window` ns before it, or null. */
  latestSee(zone, t, window) {
    const times = this.seeTimesByZone[zone];
    if (!times) return null;
    const k = bisectRight(times, t) - 1;
    if (k < 0) return null;
    const see = this.data.sees[this.seesByZone[zone][k]];
    return t - see.t < (window === undefined ? this.second : window) ? see : null;
  }

  /** {codes, bodies}: the wall marker codes and token bodies any see() captured in (t - 1 s, t] returned. */
  seenRecently(t) {
    const lo = bisectRight(this.seeTimes, t - this.second), hi = bisectRight(this.seeTimes, t);
    const codes = new Set(), bodies = new Set();
    for (let i = lo; i < hi; i++) {
      for (const c of this.data.sees[i].codes) codes.add(c);
      for (const b of this.data.sees[i].bodies) bodies.add(b);
    }
    return { codes, bodies };
  }

  // -- timeline marks ----------------------------------------------------------------------------

  /** The distinct times of the events of robot `zone` (null: all) and `kind` (null: any). */
  markTimesOf(zone, kind) {
    const key = `${zone}/${kind}`;
    let times = this.markCache.get(key);
    if (!times) {
      const all = this.data.marks.filter((m) => (zone === null || m[1] === zone) && (kind === null || m[2] === kind));
      times = [...new Set(all.map((m) => m[0]))].sort((a, b) => a - b);
      this.markCache.set(key, times);
    }
    return times;
  }

  /** The time of the first event strictly after t (same filters as markTimesOf), or null. */
  nextMark(t, zone, kind) {
    const times = this.markTimesOf(zone, kind);
    const k = bisectRight(times, t);
    return k < times.length ? times[k] : null;
  }

  /** The time of the last event strictly before t, or null. */
  prevMark(t, zone, kind) {
    const times = this.markTimesOf(zone, kind);
    const k = bisectLeft(times, t) - 1;
    return k >= 0 ? times[k] : null;
  }

  /** The descriptions of the events at exactly t. */
  marksAt(t, zone, kind) {
    const lo = bisectLeft(this.markTimes, t), hi = bisectRight(this.markTimes, t);
    return this.data.marks.slice(lo, hi)
      .filter((m) => (zone === null || m[1] === zone) && (kind === null || m[2] === kind)).map((m) => m[3]);
  }
}

RC.Match = Match;
RC.bisectRight = bisectRight;
})(window.RC);
