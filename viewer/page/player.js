/* player.js: the exported page's player. One playback state (the cursor, playing, speed and what
   is shown), the controls and keys that change it, and the parts of the page that show it: the
   3D scene (boxes, labels, beams, camera) and the panels (time, consoles, scoreboard, events, and
   story.js's event strip, score plot, latest score changes and end banner).
   Each panel is a function of (match, state) in PANELS, called whenever the state changes, that
   redraws only when what it shows has changed; a new panel is one more entry there.

   window.robocon is the page's interface for scripts and tests: `ready` (a promise), `data`,
   `match`, `state()`, `seek(t_ns)`, `project([x, y, z])` (page pixels of a world point). */
"use strict";
window.RC = window.RC || {};
(function (RC) {

const $ = (id) => document.getElementById(id);
const HIDE = "translate(-9999px, -9999px)";

function el(tag, attrs, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "class") node.className = v; else if (k === "style") node.style.cssText = v; else node.setAttribute(k, v);
  }
  for (const child of children) node.append(child);  // strings become text nodes, never markup
  return node;
}

let NS;  // nanoseconds per second: the page's data.second, set at the start
const SLIDER_NS = 1e6;  // the time slider moves in steps of a millisecond

function seconds(t) { return (t / NS).toFixed(3); }
function speedLabel(s) { return `${s}x`; }

async function inflate(base64) {
  const text = atob(base64);
  const bytes = new Uint8Array(text.length);
  for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
  return new Response(stream).arrayBuffer();
}

const ARRAY_TYPES = { f4: Float32Array, f8: Float64Array, i4: Int32Array, u1: Uint8Array };

function unpack(buffer, table) {
  const out = {};
  for (const [name, { dtype, offset, shape }] of Object.entries(table)) {
    out[name] = new ARRAY_TYPES[dtype](buffer, offset, shape.reduce((a, b) => a * b, 1));
  }
  return out;
}

// -- the 3D scene --------------------------------------------------------------------------------

class Scene {
  /** The scene of `match`, and of `other` (match b, or null) as ghosts over it. */
  constructor(match, canvas, labelLayer, other) {
    this.match = match;
    this.other = other;
    this.canvas = canvas;
    const d = match.data.scene, a = match.arrays;
    this.nStatic = a.static_scale.length / 3;
    this.nInst = a.inst_scale.length / 3;
    const n = this.nStatic + this.nInst;
    this.pose = new Float32Array(4 * n);
    this.offset = new Float32Array(4 * n);
    this.scale = new Float32Array(3 * n);
    this.colour = new Uint8Array(3 * n);
    for (let i = 0; i < this.nStatic; i++) this.pose[4 * i + 3] = 1;
    this.offset.set(a.static_offset, 0);
    this.offset.set(a.inst_offset, 4 * this.nStatic);
    this.baseScale = new Float32Array(3 * n);
    this.baseScale.set(a.static_scale, 0);
    this.baseScale.set(a.inst_scale, 3 * this.nStatic);
    this.scale.set(this.baseScale);
    this.baseColour = new Uint8Array(3 * n);
    this.baseColour.set(a.static_colour, 0);
    this.baseColour.set(a.inst_colour, 3 * this.nStatic);
    this.colour.set(this.baseColour);
    this.seenColour = hexBytes(d.colours.seen);
    this.camera = new RC.Camera();
    this.camera.fov = d.camera.fov;
    this.renderer = null;
    this.nGhosts = other ? a.b_inst_scale.length / 3 : 0;
    this.ghostPose = new Float32Array(4 * this.nGhosts);
    this.shownGhostFrame = null;
    try {
      this.renderer = new RC.Renderer(canvas, n, this.nGhosts, other ? match.data.other.ghost_opacity : undefined);
      this.renderer.setBoxes("offset", this.offset);
      if (this.nGhosts) {
        this.renderer.setBoxes("offset", a.b_inst_offset, true);
        this.renderer.setBoxes("scale", a.b_inst_scale, true);
        this.renderer.setBoxes("colour", a.b_inst_colour, true);
      }
    } catch (error) {
      this.error = String(error.message || error);
    }
    // Labels: wall marker codes (fixed), one per body, and a pool for rejected markers.
    this.labelLayer = labelLayer;
    this.markerLabels = d.marker_labels.map((m) => this.label(m.text, "marker", m.position));
    this.bodyLabels = d.bodies.map((b) => this.label(b.label, b.kind, null));
    this.rejectLabels = [];
    this.shownFrame = null;
    this.beamKey = null;
    this.highlightKey = null;
  }

  label(text, kind, position) {
    const node = el("div", { class: `label ${kind}` }, text);
    node.style.transform = HIDE;
    this.labelLayer.append(node);
    return { node, position, shown: true };
  }

  /** Put the bodies where they are at frame f. */
  placeBodies(f) {
    if (f === this.shownFrame) return;
    this.shownFrame = f;
    const m = this.match, base = 4 * this.nStatic;
    const poses = posesAt(m, f);
    placeInstances(poses, m.arrays.inst_body, this.pose, base, this.nInst);
    m.data.scene.bodies.forEach((b, i) => {
      const p = poses[i];
      this.bodyLabels[i].position = Number.isNaN(p[0]) ? null : [p[0], p[1], b.label_z];
    });
    if (this.renderer) this.renderer.setBoxes("pose", this.pose);
  }

  /** Put match b's bodies (the ghosts) where they are at its frame g. */
  placeGhosts(g) {
    if (!this.nGhosts || g === this.shownGhostFrame) return;
    this.shownGhostFrame = g;
    placeInstances(posesAt(this.other, g), this.match.arrays.b_inst_body, this.ghostPose, 0, this.nGhosts);
    if (this.renderer) this.renderer.setBoxes("pose", this.ghostPose, true);
  }

  /** Draw the beams of the see() records `sees`, their rejection labels if `readable`, and the
      markers and tokens seen in the last second. */
  showVision(sees, readable, seen) {
    const key = sees.map((s) => s.t + "/" + s.zone).join(",") + (readable ? "+" : "-");
    if (key !== this.beamKey) {
      this.beamKey = key;
      const segs = this.match.arrays.beam_segments, cols = this.match.arrays.beam_colours;
      const count = sees.reduce((n, s) => n + s.segments[1], 0);
      const starts = new Float32Array(3 * count), ends = new Float32Array(3 * count), colours = new Uint8Array(3 * count);
      let k = 0;
      for (const s of sees) {
        const [first, n] = s.segments;
        for (let j = first; j < first + n; j++, k++) {
          starts.set(segs.subarray(6 * j, 6 * j + 3), 3 * k);
          ends.set(segs.subarray(6 * j + 3, 6 * j + 6), 3 * k);
          colours.set(cols.subarray(3 * j, 3 * j + 3), 3 * k);
        }
      }
      if (this.renderer) this.renderer.setSegments(starts, ends, colours);
      const labels = readable ? sees.flatMap((s) => s.labels) : [];
      while (this.rejectLabels.length < labels.length) this.rejectLabels.push(this.label("", "rejected", null));
      this.rejectLabels.forEach((label, i) => {
        if (i < labels.length) {
          const [text, x, y, z] = labels[i];
          if (label.node.textContent !== text) label.node.textContent = text;
          label.position = [x, y, z];
        } else {
          label.position = null;
        }
      });
    }
    const hkey = [...seen.codes].sort().join(",") + "|" + [...seen.bodies].sort().join(",");
    if (hkey !== this.highlightKey) {
      this.highlightKey = hkey;
      const d = this.match.data.scene;
      this.colour.set(this.baseColour);
      d.marker_codes.forEach((code, i) => {
        if (seen.codes.has(code)) this.colour.set(this.seenColour, 3 * (d.marker_first + i));
      });
      this.scale.set(this.baseScale);
      for (const [b, inst, sx, sy, sz] of d.halos) {
        if (seen.bodies.has(b)) this.scale.set([sx, sy, sz], 3 * (this.nStatic + inst));
      }
      if (this.renderer) {
        this.renderer.setBoxes("colour", this.colour);
        this.renderer.setBoxes("scale", this.scale);
      }
    }
  }

  /** Canvas pixel of a world point with the current camera, or null if behind it. */
  project(p) {
    return this.camera.project(p, this.canvas.clientWidth, this.canvas.clientHeight);
  }

  draw(showLabels) {
    if (this.renderer) {
      this.renderer.resize();
      this.renderer.draw(this.camera);
    }
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    for (const label of [...this.markerLabels, ...this.bodyLabels, ...this.rejectLabels]) {
      const shown = showLabels || label.node.classList.contains("rejected");
      const p = shown && label.position ? this.project(label.position) : null;
      const inside = p && p[0] > -50 && p[0] < w + 50 && p[1] > -20 && p[1] < h + 20;
      label.node.style.transform = inside
        ? `translate(${p[0].toFixed(1)}px, ${p[1].toFixed(1)}px) translate(-50%, -100%)` : HIDE;
    }
  }
}

/** Every body's [x, y, theta] at frame f of match m. */
function posesAt(m, f) {
  const poses = [];
  for (let b = 0; b < m.nBodies; b++) poses.push(m.pose(b, f));
  return poses;
}

/** Write n instances' poses (x, y, theta, 1 if shown) from their bodies' into `out` from `base`. */
function placeInstances(poses, body, out, base, n) {
  for (let i = 0; i < n; i++) {
    const p = poses[body[i]], k = base + 4 * i;
    const shown = !(Number.isNaN(p[0]) || Number.isNaN(p[1]) || Number.isNaN(p[2]));
    out[k] = shown ? p[0] : 0; out[k + 1] = shown ? p[1] : 0;
    out[k + 2] = shown ? p[2] : 0; out[k + 3] = shown ? 1 : 0;
  }
}

function hexBytes(hex) {
  return new Uint8Array([1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16)));
}

// -- the player ----------------------------------------------------------------------------------

class Player {
  /** The player of `match`, with `other` (match b, or null) on its timeline. */
  constructor(match, other) {
    this.match = match;
    this.other = other;
    const d = match.data;
    this.state = {
      // The first robot's beams, as in the live viewer: four robots' at once are a tangle.
      t: match.start, playing: false, speed: 1, loop: false, beams: true,
      beamsOf: match.zones.length ? match.zones[0] : null, labels: true,
      camera: { mode: "overview", zone: null }, consoleZone: match.zones.length ? match.zones[0] : null,
      consoleOf: "a", eventZone: null, eventKind: null,
    };
    this.scene = new Scene(match, $("scene"), $("labels"), other);
    this.keys = {};  // what each panel last showed
    this.userMoved = false;  // whether the overview camera was moved by hand
    this.dirty = true;
    this.last = null;
    this.buildControls(d);
    this.story = new RC.Story(this);
    this.overview();
    $("stage-message").textContent = this.scene.error ? `The arena cannot be drawn: ${this.scene.error}.` : "";
    new ResizeObserver(() => {
      if (this.state.camera.mode === "overview" && !this.userMoved) this.overview();  // refit to the new shape
      this.changed();
    }).observe($("stage"));
    this.changed();
    requestAnimationFrame((now) => this.tick(now));
  }

  // -- controls ----------------------------------------------------------------------------------

  buildControls(d) {
    const m = this.match, s = this.state;
    const slider = $("slider");
    slider.min = String(Math.round(m.start / SLIDER_NS));
    slider.max = String(Math.max(Math.round(m.end / SLIDER_NS), Math.round(m.start / SLIDER_NS) + 1));
    slider.addEventListener("input", () => this.seek(Number(slider.value) * SLIDER_NS, false));
    this.buildTicks();
    $("play").addEventListener("click", () => this.togglePlay());
    for (const button of document.querySelectorAll("[data-step]")) {
      button.addEventListener("click", () => {
        const v = button.dataset.step, n = v.startsWith("-") ? -1 : 1;
        if (v.endsWith("f")) this.stepFrames(n); else this.stepSeconds(n);
      });
    }
    const speed = $("speed");
    for (const v of d.speeds) speed.append(el("option", { value: String(v) }, speedLabel(v)));
    speed.value = "1";
    speed.addEventListener("change", () => { s.speed = Number(speed.value); this.changed(); });
    $("loop").addEventListener("change", (e) => { s.loop = e.target.checked; });

    const zoneOf = (value) => (value === "all" ? null : Number(value));
    const robots = [["all", "all robots"],
      ...m.data.robots.map((r) => [String(r.zone), `robot ${r.zone} · ${r.program}`])];
    for (const [value, text] of robots) $("event-robot").append(el("option", { value }, text));
    $("event-robot").addEventListener("change", (e) => {
      s.eventZone = zoneOf(e.target.value);
      if (s.eventZone !== null) this.selectBeams(s.eventZone);
      this.changed();
    });
    for (const [label, kind] of Object.entries(d.kind_labels)) {
      $("event-kind").append(el("option", { value: kind || "" }, label));
    }
    $("event-kind").addEventListener("change", (e) => { s.eventKind = e.target.value || null; this.changed(); });
    $("event-prev").addEventListener("click", () => this.jumpEvent(-1));
    $("event-next").addEventListener("click", () => this.jumpEvent(1));

    $("beams").addEventListener("change", (e) => { s.beams = e.target.checked; this.changed(); });
    for (const [value, text] of [...m.zones.map((z) => [String(z), `of robot ${z}`]), ["all", "of all robots"]]) {
      $("beams-of").append(el("option", { value }, text));
    }
    $("beams-of").value = s.beamsOf === null ? "all" : String(s.beamsOf);
    $("beams-of").addEventListener("change", (e) => { s.beamsOf = zoneOf(e.target.value); this.changed(); });
    $("labels-on").addEventListener("change", (e) => { s.labels = e.target.checked; this.changed(); });
    const cameras = [["overview", "overview"], ...m.zones.map((z) => [`follow/${z}`, `follow robot ${z}`]),
      ...m.zones.map((z) => [`robot/${z}`, `robot ${z}'s camera`])];
    for (const [value, text] of cameras) $("camera").append(el("option", { value }, text));
    $("camera").addEventListener("change", (e) => this.setCamera(e.target.value));
    $("reset-view").addEventListener("click", () => this.setCamera("overview"));
    // The final breakdown's times (panels.final_html) go to the moment each line was earned.
    document.addEventListener("click", (e) => {
      const link = e.target instanceof Element ? e.target.closest("[data-seek]") : null;
      if (!link) return;
      e.preventDefault();
      this.pause();
      this.seek(Math.round(parseFloat(link.dataset.seek) * NS));
    });

    const tabs = $("console-tabs");
    this.tabs = {};  // "a0", "b0", ...: match and robot
    for (const [which, match] of [["a", m], ["b", this.other]]) {
      for (const r of match ? match.data.robots : []) {
        const tab = el("button", { role: "tab", "aria-selected": String(which === "a" && r.zone === s.consoleZone) },
          el("span", { class: "chip", style: `background:${r.colour}` }), which === "b" ? `b ${r.zone}` : `Robot ${r.zone}`);
        if (which === "b") tab.title = `robot ${r.zone} of match b`;
        tab.addEventListener("click", () => { s.consoleZone = r.zone; s.consoleOf = which; this.changed(); });
        tabs.append(tab);
        this.tabs[which + r.zone] = tab;
      }
    }
    const jump = $("jump-divergence");
    if (jump) jump.addEventListener("click", () => { this.pause(); this.seek(d.other.divergence); });
    this.bindPointer();
    document.addEventListener("keydown", (e) => this.onKey(e));
  }

  buildTicks() {
    const m = this.match, lo = m.start / NS, hi = Math.max(m.end / NS, lo + 0.01);
    const step = hi > 60 ? 30 : hi > 20 ? 10 : hi > 1 ? 1 : 0.1;
    const ticks = $("ticks");
    for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9; v += step) {
      ticks.append(el("span", { style: `left:${((v - lo) / (hi - lo) * 100).toFixed(2)}%` }, `${+v.toFixed(2)}`));
    }
  }

  onKey(e) {
    const target = e.target;
    if (target && (target.tagName === "SELECT" || (target.tagName === "INPUT" && target.type === "text"))) return;
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    const m = this.match;
    const actions = {
      " ": () => this.togglePlay(),
      ArrowRight: () => (e.shiftKey ? this.stepSeconds(1) : this.stepFrames(1)),
      ArrowLeft: () => (e.shiftKey ? this.stepSeconds(-1) : this.stepFrames(-1)),
      ArrowUp: () => this.changeSpeed(1),
      ArrowDown: () => this.changeSpeed(-1),
      n: () => this.jumpEvent(1), N: () => this.jumpEvent(1),
      p: () => this.jumpEvent(-1), P: () => this.jumpEvent(-1),
      Home: () => this.seek(m.start),
      End: () => this.seek(m.end),
      b: () => this.toggleBeams(), B: () => this.toggleBeams(),
    };
    const action = actions[e.key];
    if (action) {
      e.preventDefault();
      action();
    }
  }

  bindPointer() {
    const canvas = $("scene");
    let drag = null;
    canvas.addEventListener("contextmenu", (e) => e.preventDefault());
    canvas.addEventListener("pointerdown", (e) => {
      drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey };
      canvas.setPointerCapture(e.pointerId);
    });
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      if (!dx && !dy) return;
      drag.x = e.clientX; drag.y = e.clientY;
      this.freeCamera();
      if (drag.pan) this.scene.camera.pan(dx, dy, canvas.clientHeight); else this.scene.camera.orbit(dx, dy);
      this.dirty = true;
    });
    canvas.addEventListener("pointerup", () => { drag = null; });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      this.freeCamera();
      this.scene.camera.zoom(Math.exp(e.deltaY * 0.001));
      this.dirty = true;
    }, { passive: false });
  }

  /** The camera is moved by hand: from a robot's view it goes back to a free overview. */
  freeCamera() {
    this.userMoved = true;
    if (this.state.camera.mode !== "overview") {
      this.state.camera = { mode: "overview", zone: null };
      $("camera").value = "overview";
    }
  }

  /** Show robot `zone`'s beams, unless every robot's are asked for (as the live viewer does). */
  selectBeams(zone) {
    if (this.state.beamsOf === null) return;
    this.state.beamsOf = zone;
    $("beams-of").value = String(zone);
  }

  setCamera(value) {
    const [mode, zone] = value.split("/");
    this.state.camera = { mode, zone: zone === undefined ? null : Number(zone) };
    if (zone !== undefined) this.selectBeams(Number(zone));
    $("camera").value = value;
    if (mode === "overview") this.overview();
    this.changed();
  }

  /** Frame the whole arena from the south, fitted to the canvas (the live viewer's overview). */
  overview() {
    const c = this.match.data.scene.camera, canvas = $("scene");
    const aspect = canvas.clientWidth / Math.max(canvas.clientHeight, 1);
    const fits = c.overview;
    let k = 0;
    while (k < fits.length - 2 && fits[k + 1][0] < aspect) k++;
    const [a0, ...p0] = fits[k], [a1, ...p1] = fits[k + 1];
    const u = Math.min(Math.max((aspect - a0) / (a1 - a0), 0), 1);
    this.scene.camera.place(p0.map((v, i) => v + u * (p1[i] - v)), c.look_at, c.fov);
    this.userMoved = false;
    this.dirty = true;
  }

  // -- playback actions ----------------------------------------------------------------------------

  seek(t, moveSlider = true) {
    this.state.t = this.match.clamp(t);
    this.sliderLocked = !moveSlider;
    this.changed();
  }

  pause() { this.state.playing = false; }

  stepFrames(n) { this.pause(); this.seek(this.match.stepFrames(this.state.t, n)); }

  stepSeconds(n) { this.pause(); this.seek(this.match.stepSeconds(this.state.t, n)); }

  togglePlay() {
    const s = this.state;
    if (s.playing) {
      s.playing = false;
    } else {
      if (s.t >= this.match.end) s.t = this.match.start;  // play again from the start
      s.playing = true;
      this.last = null;
    }
    this.changed();
  }

  changeSpeed(direction) {
    const speeds = this.match.data.speeds, s = this.state;
    let k = 0;
    speeds.forEach((v, i) => { if (Math.abs(v - s.speed) < Math.abs(speeds[k] - s.speed)) k = i; });
    s.speed = speeds[Math.min(Math.max(k + direction, 0), speeds.length - 1)];
    $("speed").value = String(s.speed);
    this.changed();
  }

  toggleBeams() {
    this.state.beams = !this.state.beams;
    $("beams").checked = this.state.beams;
    this.changed();
  }

  /** Jump to the next (direction > 0) or previous event of the chosen robot and kind. */
  jumpEvent(direction) {
    const m = this.match, s = this.state;
    const t = direction > 0 ? m.nextMark(s.t, s.eventZone, s.eventKind) : m.prevMark(s.t, s.eventZone, s.eventKind);
    const box = $("event-text");
    if (t === null) {
      box.replaceChildren(el("div", { style: "color:#888" },
        `no ${direction > 0 ? "later" : "earlier"} event${s.eventZone === null ? "" : ` for robot ${s.eventZone}`}`));
      return;
    }
    this.pause();
    this.seek(t);
    const texts = m.marksAt(t, s.eventZone, s.eventKind);
    box.replaceChildren(el("b", {}, `${seconds(t)} s`), ...texts.slice(0, 6).map((x) => el("div", {}, x)),
      ...(texts.length > 6 ? [el("div", { style: "color:#888" }, `… and ${texts.length - 6} more`)] : []));
  }

  tick(now) {
    const s = this.state, m = this.match;
    if (s.playing) {
      const dt = this.last === null ? 0 : (now - this.last) / 1000;
      this.last = now;
      let t = s.t + Math.round(dt * s.speed * NS);
      if (t >= m.end) {
        if (s.loop) t = m.start; else { t = m.end; s.playing = false; }
      }
      s.t = t;
      this.changed();
    } else {
      this.last = null;
    }
    if (this.dirty) {
      this.dirty = false;
      this.render();
    }
    requestAnimationFrame((n) => this.tick(n));
  }

  changed() {
    this.dirty = true;
  }

  // -- showing the state ---------------------------------------------------------------------------

  render() {
    const m = this.match, s = this.state;
    this.scene.placeBodies(m.frameAt(s.t));
    if (this.other) this.scene.placeGhosts(this.other.frameAt(s.t));
    this.placeCamera();
    for (const panel of PANELS) panel(this, m, s);
    this.scene.draw(s.labels);
  }

  placeCamera() {
    const { mode, zone } = this.state.camera;
    if (mode !== "robot") this.showImageFrame(null);
    if (mode === "overview") return;
    const m = this.match, d = m.data;
    const b = d.scene.bodies.findIndex((body) => body.kind === "robot" && body.ident === zone);
    if (b < 0) return;
    const [x, y, th] = m.pose(b, m.frameAt(this.state.t));
    if (Number.isNaN(x)) return;
    const c = Math.cos(th), s = Math.sin(th);
    if (mode === "follow") {
      const f = d.scene.camera.follow;
      this.scene.camera.place([x - f.back * c, y - f.back * s, f.height],
        [x + f.ahead * c, y + f.ahead * s, f.look_height], d.scene.camera.fov);
    } else {
      const robot = d.robots.find((r) => r.zone === zone);
      const cam = (robot && robot.camera) || {}, fwd = cam.forward === undefined ? 0.2 : cam.forward;
      const height = cam.height === undefined ? 0.2 : cam.height, pitch = (cam.pitch || 0) * Math.PI / 180;
      const position = [x + fwd * c, y + fwd * s, height];
      // The whole image at its own aspect, whatever the canvas's shape (geometry.camera_view_fov):
      // the camera's vertical field where the canvas is wider than the image, more where narrower.
      const see = m.latestSee(zone, this.state.t, Infinity);
      const [w, h, fx, fy] = see && see.image ? see.image : d.scene.camera.default_image;
      const canvas = $("scene"), aspect = canvas.clientWidth / Math.max(canvas.clientHeight, 1);
      const tanV = h / 2 / fy, tanH = w / 2 / fx, half = Math.max(tanV, tanH / aspect);
      this.scene.camera.place(position, [position[0] + Math.cos(pitch) * c, position[1] + Math.cos(pitch) * s,
        position[2] + Math.sin(pitch)], 2 * Math.atan(half));
      this.showImageFrame([tanH / (half * aspect), tanV / half]);
    }
  }

  /** Frame the camera's image: [its width, its height] as fractions of the canvas's, centred
      (the image's centre is on the optical axis); null hides the frame. */
  showImageFrame(size) {
    const key = size ? size.map((v) => v.toFixed(5)).join() : "";
    if (key === this.frameKey) return;
    this.frameKey = key;
    const frame = $("image-frame");
    frame.hidden = !size;
    if (!size) return;
    const [fw, fh] = size;
    Object.assign(frame.style, { left: `${(1 - fw) / 2 * 100}%`, top: `${(1 - fh) / 2 * 100}%`,
      width: `${fw * 100}%`, height: `${fh * 100}%` });
  }

  /** The page's interface for scripts and tests (window.robocon). */
  api() {
    const stage = $("scene");
    return {
      data: this.match.data,
      match: this.match,
      other: this.other,
      state: () => ({ ...this.state, frame: this.match.frameAt(this.state.t), scores: this.match.scoreAt(this.state.t),
        ...(this.other ? { otherFrame: this.other.frameAt(this.state.t), otherScores: this.other.scoreAt(this.state.t) } : {}) }),
      seek: (t) => { this.pause(); this.seek(t); this.render(); this.dirty = false; },
      project: (p) => {
        const q = this.scene.project(p), box = stage.getBoundingClientRect();
        return q && [box.left + q[0], box.top + q[1]];
      },
    };
  }
}

// -- panels: each shows part of the state and redraws only when that part changed ---------------

function timePanel(player, m, s) {
  const key = [s.t, s.playing, s.speed].join();
  if (player.keys.time === key) return;
  player.keys.time = key;
  // Lines of fixed content, so that the slider below never moves.
  const parts = [el("div", {}, el("b", {}, `${(s.t / NS).toFixed(2)} s`), ` / ${(m.end / NS).toFixed(2)} s`),
    el("div", { class: "quiet" },
      `frame ${m.frameAt(s.t)} · ${s.playing ? "playing" : "paused"} · ${speedLabel(s.speed)}`)];
  if (!m.data.complete) {
    parts.push(el("div", { class: "ends" }, `⚠ the recording ends at ${m.data.recorded_until.toFixed(2)} s`));
  }
  $("time").replaceChildren(...parts);
  if (!player.sliderLocked) $("slider").value = String(Math.round(s.t / SLIDER_NS));
  player.sliderLocked = false;
  $("play").textContent = s.playing ? "Pause" : "Play";
}

function visionPanel(player, m, s) {
  const own = s.camera.mode === "robot" ? s.camera.zone : null;
  const zones = m.zones.filter((z) => z !== own && (s.beamsOf === null || s.beamsOf === z));
  const sees = s.beams ? zones.map((z) => m.latestSee(z, s.t)).filter((x) => x) : [];
  // Faster than 2x, see() records follow each other faster than anyone can read their labels.
  const readable = !(s.playing && s.speed > 2);
  const seen = s.beams ? m.seenRecently(s.t) : { codes: new Set(), bodies: new Set() };
  player.scene.showVision(sees, readable, seen);
}

function consolePanel(player, a, s) {
  const zone = s.consoleZone;
  for (const [which, match] of [["a", a], ["b", player.other]]) {
    for (const z of match ? match.zones : []) {
      const crashed = match.robotState(z, s.t).status === "crashed";
      const tab = player.tabs[which + z];
      tab.setAttribute("aria-selected", String(z === zone && which === s.consoleOf));
      tab.classList.toggle("status-crashed", crashed);
    }
  }
  if (zone === null) return;
  const m = s.consoleOf === "b" ? player.other : a;  // the console shown is of match a or b
  const n = m.consoleCount(zone, s.t), state = m.robotState(zone, s.t);
  const key = [s.consoleOf, zone, n, state.status].join();
  if (player.keys.console === key) return;
  player.keys.console = key;
  const robot = m.data.robots.find((r) => r.zone === zone);
  const [lines] = m.console(zone, s.t, m.data.console_lines);
  const head = el("div", { class: "console-head" }, el("span", { class: "chip", style: `background:${robot.colour}` }),
    el("b", {}, `robot ${zone}${s.consoleOf === "b" ? " (b)" : ""}`), ` · ${robot.program} · `, el("span", { class: `status-${state.status}` }, state.status),
    state.status === "finished" ? ` (${state.detail})` : "", ` · ${n} line${n === 1 ? "" : "s"}`);
  const parts = [head];
  if (state.status === "crashed") {
    const crash = el("div", { class: "crash" }, el("b", {}, `⚠ crashed at ${seconds(state.t)} s: ${state.detail}`));
    if (state.traceback) crash.append(el("pre", {}, state.traceback));
    parts.push(crash);
  }
  const rows = [];
  if (n > lines.length) rows.push(el("div", { class: "more" }, `… ${n - lines.length} earlier lines`));
  for (const [t, stream, text, where] of lines) {
    rows.push(el("div", { class: `line ${stream}`, style: m.data.stream_style[stream] || "" },
      el("span", { class: "t" }, seconds(t)), " ", ...(where ? [el("span", { class: "where" }, where), " "] : []), text));
  }
  if (!rows.length) rows.push(el("div", { class: "t" }, "(nothing printed yet)"));
  parts.push(el("div", { class: "console-lines" }, el("div", {}, ...rows)));
  $("console").replaceChildren(...parts);
}

function scorePanel(player, m, s) {
  const scores = m.scoreAt(s.t), other = player.other ? player.other.scoreAt(s.t) : null;
  const key = scores.join() + "|" + (other ? other.join() : "");
  if (player.keys.score === key) return;
  player.keys.score = key;
  const programs = {};
  for (const r of m.data.robots) programs[r.zone] = r.program;
  // With match b: a column of its scores beside a's, red where they differ.
  const head = other ? [el("tr", { class: "ab" }, el("td"), el("td"), el("td", { class: "points" }, "a"),
    el("td", { class: "points" }, "b"))] : [];
  $("scoreboard").replaceChildren(...head, ...m.data.scores.teams.map(({ team, name, colour }, i) => el("tr", { "data-team": String(team) },
    el("td", {}, el("span", { class: "chip", style: `background:${colour}` }), name || String(team)),
    el("td", { class: "program" }, programs[team] || "-"),
    el("td", { class: "points" }, String(scores[i])),
    ...(other ? [el("td", { class: `points b${other[i] !== scores[i] ? " differs" : ""}` }, String(other[i]))] : []))));
}

/** What differs between a and b at the cursor (data.other.at, tabulated every 16 steps of a). */
function differencesPanel(player, m, s) {
  const o = m.data.other;
  if (!o) return;
  const k = Math.max(RC.bisectRight(o.at.times, s.t) - 1, 0);
  if (player.keys.differences === k) return;
  player.keys.differences = k;
  $("at-head").textContent = `At ${(o.at.times[k] / NS).toFixed(2)} s`;
  $("at-lines").replaceChildren(...(o.at.lines[k] || []).map((text) => el("div", {}, text)));
}

/** The event strip, the score plot's cursor, the latest score changes and the end banner (story.js). */
function storyPanel(player, m, s) {
  player.story.render(m, s);
}

const PANELS = [timePanel, visionPanel, consolePanel, scorePanel, differencesPanel, storyPanel];

// -- start ---------------------------------------------------------------------------------------

/** Match b of a page of two, indexed as match a is (its consoles, robots, scores and poses). */
function otherMatch(data, arrays) {
  const o = data.other;
  const d = { scene: { bodies: new Array(o.n_bodies) }, start: o.start, end: o.end, second: data.second,
    robots: o.robots, consoles: o.consoles, sees: [], marks: [], scores: o.scores, stream_style: data.stream_style,
    console_lines: data.console_lines };
  return new RC.Match(d, { times: arrays.b_times, poses: arrays.b_poses });
}

async function start() {
  if (typeof DecompressionStream === "undefined") {
    throw new Error("this browser is too old to play the match (it needs DecompressionStream: " +
      "Chrome or Edge 80, Firefox 113, Safari 16.4 or newer)");
  }
  const [text, buffer] = await Promise.all([inflate($("robocon-data").textContent.trim()),
    inflate($("robocon-arrays").textContent.trim())]);
  const data = JSON.parse(new TextDecoder().decode(text));
  NS = data.second;
  const arrays = unpack(buffer, data.arrays);
  const match = new RC.Match(data, arrays);
  const player = new Player(match, data.other ? otherMatch(data, arrays) : null);
  return player.api();
}

const ready = start();
window.robocon = { ready };
ready.then((api) => Object.assign(window.robocon, api), (error) => {
  $("stage-message").textContent = `This match cannot be played: ${error.message || error}`;
});
RC.Player = Player;
RC.PANELS = PANELS;
})(window.RC);
