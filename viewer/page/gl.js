/* gl.js: the exported page's 3D view. A camera (perspective, z up, metres, like the arena's frame:
   x east, y north) with orbit controls, and a small WebGL2 renderer that draws two things: boxes,
   every one an instance of a unit cube carried by a body pose (x, y, theta) with an offset in the
   body's frame, an extra yaw, a size and a colour (the arena's static boxes have pose 0), and thick
   line segments (the vision beams). A second set of boxes, if asked for, is drawn see-through over
   the first: match b's bodies as ghosts, when two matches are compared. */
"use strict";
window.RC = window.RC || {};
(function (RC) {

// -- 4x4 matrices, column-major as WebGL wants them -------------------------------------------

function perspective(fovy, aspect, near, far) {
  const f = 1 / Math.tan(fovy / 2), nf = 1 / (near - far);
  return new Float32Array([f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) * nf, -1, 0, 0, 2 * far * near * nf, 0]);
}

function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
function norm(a) { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; }
function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

function lookAt(eye, target, up) {
  const z = norm(sub(eye, target));
  let x = cross(up, z);
  if (Math.hypot(x[0], x[1], x[2]) < 1e-9) x = cross([0, 1, 0], z);  // looking straight down
  x = norm(x);
  const y = cross(z, x);
  return new Float32Array([x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0,
    -dot(x, eye), -dot(y, eye), -dot(z, eye), 1]);
}

function multiply(a, b) {
  const out = new Float32Array(16);
  for (let c = 0; c < 4; c++) {
    for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      out[c * 4 + r] = s;
    }
  }
  return out;
}

// -- the camera --------------------------------------------------------------------------------

class Camera {
  constructor() {
    this.position = [0, -6, 6];
    this.target = [0, 0, 0];
    this.fov = 75 * Math.PI / 180;  // vertical, radians
    this.near = 0.01;
    this.far = 200;
  }

  place(position, target, fov) {
    this.position = position.slice();
    this.target = target.slice();
    if (fov) this.fov = fov;
  }

  viewProjection(width, height) {
    const view = lookAt(this.position, this.target, [0, 0, 1]);
    return multiply(perspective(this.fov, width / Math.max(height, 1), this.near, this.far), view);
  }

  /** Canvas pixel [x, y] of a world point, or null if it is behind the camera. */
  project(p, width, height) {
    const m = this.viewProjection(width, height);
    const x = m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12];
    const y = m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13];
    const w = m[3] * p[0] + m[7] * p[1] + m[11] * p[2] + m[15];
    if (w <= this.near) return null;
    return [(x / w + 1) / 2 * width, (1 - y / w) / 2 * height];
  }

  /** Turn the view about its target: dx, dy in pixels. */
  orbit(dx, dy) {
    const o = sub(this.position, this.target);
    const r = Math.hypot(o[0], o[1], o[2]);
    let azimuth = Math.atan2(o[1], o[0]) - dx * 0.006;
    let elevation = Math.asin(Math.max(-1, Math.min(1, o[2] / r))) + dy * 0.006;
    elevation = Math.max(-0.2, Math.min(1.55, elevation));
    this.position = [this.target[0] + r * Math.cos(elevation) * Math.cos(azimuth),
      this.target[1] + r * Math.cos(elevation) * Math.sin(azimuth), this.target[2] + r * Math.sin(elevation)];
  }

  /** Move the view sideways and up/down with the pointer: dx, dy in pixels of a view `height` high. */
  pan(dx, dy, height) {
    const forward = norm(sub(this.target, this.position));
    let right = cross(forward, [0, 0, 1]);
    if (Math.hypot(right[0], right[1], right[2]) < 1e-9) right = [1, 0, 0];
    right = norm(right);
    const up = cross(right, forward);
    const r = Math.hypot(...sub(this.position, this.target));
    const k = 2 * r * Math.tan(this.fov / 2) / Math.max(height, 1);
    const d = [0, 1, 2].map((i) => -dx * k * right[i] + dy * k * up[i]);
    this.position = [this.position[0] + d[0], this.position[1] + d[1], this.position[2] + d[2]];
    this.target = [this.target[0] + d[0], this.target[1] + d[1], this.target[2] + d[2]];
  }

  zoom(factor) {
    const o = sub(this.position, this.target);
    const r = Math.hypot(o[0], o[1], o[2]);
    const k = Math.max(0.2, Math.min(100, r * factor)) / r;
    this.position = [this.target[0] + o[0] * k, this.target[1] + o[1] * k, this.target[2] + o[2] * k];
  }
}

// -- the renderer --------------------------------------------------------------------------------

const BOX_VS = `#version 300 es
layout(location = 0) in vec3 a_vertex;  // a corner of the unit cube
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec4 a_pose;    // the carrying body: x, y, theta, and 1 if shown, 0 if not
layout(location = 3) in vec4 a_offset;  // x forward, y left in the body frame; z of the centre; extra yaw
layout(location = 4) in vec3 a_scale;
layout(location = 5) in vec3 a_colour;
uniform mat4 u_view_projection;
uniform vec3 u_light;
out vec3 v_colour;
void main() {
  float c = cos(a_pose.z), s = sin(a_pose.z);
  vec2 centre = a_pose.xy + vec2(c * a_offset.x - s * a_offset.y, s * a_offset.x + c * a_offset.y);
  float yaw = a_pose.z + a_offset.w;
  float cy = cos(yaw), sy = sin(yaw);
  vec3 p = a_vertex * a_scale * a_pose.w;
  vec3 world = vec3(centre + vec2(cy * p.x - sy * p.y, sy * p.x + cy * p.y), a_offset.z + p.z);
  vec3 n = vec3(cy * a_normal.x - sy * a_normal.y, sy * a_normal.x + cy * a_normal.y, a_normal.z);
  float light = 0.62 + 0.38 * max(dot(n, u_light), 0.0) - 0.1 * max(-n.z, 0.0);
  v_colour = a_colour * light;
  gl_Position = u_view_projection * vec4(world, 1.0);
}`;

const LINE_VS = `#version 300 es
layout(location = 0) in vec2 a_corner;  // x: 0 at the segment's start, 1 at its end; y: side, -1 or 1
layout(location = 1) in vec3 a_start;
layout(location = 2) in vec3 a_end;
layout(location = 3) in vec3 a_colour;
uniform mat4 u_view_projection;
uniform vec2 u_viewport;  // pixels
uniform float u_width;    // pixels
out vec3 v_colour;
void main() {
  vec4 a = u_view_projection * vec4(a_start, 1.0);
  vec4 b = u_view_projection * vec4(a_end, 1.0);
  float near = 0.01;  // clip the segment where it passes behind the camera
  if (a.w < near) a = mix(a, b, (near - a.w) / (b.w - a.w));
  if (b.w < near) b = mix(b, a, (near - b.w) / (a.w - b.w));
  vec2 sa = a.xy / a.w * u_viewport, sb = b.xy / b.w * u_viewport;
  vec2 dir = sb - sa;
  dir = length(dir) > 1e-6 ? normalize(dir) : vec2(1.0, 0.0);
  vec4 p = mix(a, b, a_corner.x);
  p.xy += vec2(-dir.y, dir.x) * a_corner.y * u_width / u_viewport * p.w;
  v_colour = a_colour;
  gl_Position = p;
}`;

const FS = `#version 300 es
precision mediump float;
in vec3 v_colour;
uniform float u_alpha;
out vec4 colour;
void main() { colour = vec4(v_colour, u_alpha); }`;

function compile(gl, vs, fs) {
  const program = gl.createProgram();
  for (const [type, source] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
    const shader = gl.createShader(type);
    gl.shaderSource(shader, source);
    gl.compileShader(shader);
    if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(shader));
    gl.attachShader(program, shader);
  }
  gl.linkProgram(program);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(program));
  return program;
}

/** (positions, normals) of the 36 vertices of a unit cube centred on the origin. */
function cube() {
  const positions = [], normals = [];
  for (let axis = 0; axis < 3; axis++) {
    for (const sign of [-1, 1]) {
      const u = (axis + 1) % 3, v = (axis + 2) % 3;
      const corner = (a, b) => { const p = [0, 0, 0]; p[axis] = sign / 2; p[u] = a / 2; p[v] = b / 2; return p; };
      // Anticlockwise seen from outside (e_u x e_v = e_axis), so that back faces can be culled: from
      // inside a box (a robot's camera in its lens) nothing of it is drawn, as in the live viewer.
      let quad = [corner(-1, -1), corner(1, -1), corner(1, 1), corner(-1, -1), corner(1, 1), corner(-1, 1)];
      if (sign < 0) quad = quad.reverse();
      const n = [0, 0, 0]; n[axis] = sign;
      for (const p of quad) { positions.push(...p); normals.push(...n); }
    }
  }
  return [new Float32Array(positions), new Float32Array(normals)];
}

class Renderer {
  /** A renderer on `canvas` for `nBoxes` boxes and `nGhosts` see-through ones (drawn with
      `ghostAlpha`); throws if the browser has no WebGL2. */
  constructor(canvas, nBoxes, nGhosts = 0, ghostAlpha = 0.35) {
    const gl = canvas.getContext("webgl2", { antialias: true });
    if (!gl) throw new Error("this browser cannot draw 3D here (no WebGL2)");
    this.gl = gl;
    this.canvas = canvas;
    this.nBoxes = nBoxes;
    this.nSegments = 0;
    this.lineWidth = 2.5;
    this.boxProgram = compile(gl, BOX_VS, FS);
    this.lineProgram = compile(gl, LINE_VS, FS);

    this.boxes = this.boxSet(nBoxes);
    this.buffers = this.boxes.buffers;
    this.ghosts = nGhosts ? this.boxSet(nGhosts) : null;
    this.ghostAlpha = ghostAlpha;

    this.lineVao = gl.createVertexArray();
    gl.bindVertexArray(this.lineVao);
    this.attribute(0, new Float32Array([0, -1, 1, -1, 1, 1, 0, -1, 1, 1, 0, 1]), 2, 0);
    this.lineBuffers = {
      start: this.attribute(1, new Float32Array(3), 3, 1, gl.DYNAMIC_DRAW),
      end: this.attribute(2, new Float32Array(3), 3, 1, gl.DYNAMIC_DRAW),
      colour: this.attribute(3, new Uint8Array(3), 3, 1, gl.DYNAMIC_DRAW, gl.UNSIGNED_BYTE),
    };
    gl.bindVertexArray(null);
    this.uniforms = {
      box: { vp: gl.getUniformLocation(this.boxProgram, "u_view_projection"),
        light: gl.getUniformLocation(this.boxProgram, "u_light"), alpha: gl.getUniformLocation(this.boxProgram, "u_alpha") },
      line: { vp: gl.getUniformLocation(this.lineProgram, "u_view_projection"),
        viewport: gl.getUniformLocation(this.lineProgram, "u_viewport"),
        width: gl.getUniformLocation(this.lineProgram, "u_width"), alpha: gl.getUniformLocation(this.lineProgram, "u_alpha") },
    };
  }

  /** A set of n boxes: its vertex array and its per-box buffers. */
  boxSet(n) {
    const gl = this.gl;
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    const [positions, normals] = cube();
    this.attribute(0, positions, 3, 0);
    this.attribute(1, normals, 3, 0);
    const buffers = {
      pose: this.attribute(2, new Float32Array(4 * n), 4, 1, gl.DYNAMIC_DRAW),
      offset: this.attribute(3, new Float32Array(4 * n), 4, 1),
      scale: this.attribute(4, new Float32Array(3 * n), 3, 1, gl.DYNAMIC_DRAW),
      colour: this.attribute(5, new Uint8Array(3 * n), 3, 1, gl.DYNAMIC_DRAW, gl.UNSIGNED_BYTE),
    };
    gl.bindVertexArray(null);
    return { vao, buffers, n };
  }

  attribute(location, data, size, divisor, usage, type) {
    const gl = this.gl;
    const buffer = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, buffer);
    gl.bufferData(gl.ARRAY_BUFFER, data, usage || gl.STATIC_DRAW);
    gl.enableVertexAttribArray(location);
    gl.vertexAttribPointer(location, size, type || gl.FLOAT, type === gl.UNSIGNED_BYTE, 0, 0);
    gl.vertexAttribDivisor(location, divisor);
    return buffer;
  }

  /** Replace one per-box array: "pose" (4 floats a box), "offset" (4), "scale" (3) or "colour" (3 bytes). */
  setBoxes(name, data, ghosts = false) {
    const gl = this.gl;
    gl.bindBuffer(gl.ARRAY_BUFFER, (ghosts ? this.ghosts : this.boxes).buffers[name]);
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.DYNAMIC_DRAW);
  }

  /** The line segments to draw: starts and ends (3 floats each a segment), colours (3 bytes). */
  setSegments(starts, ends, colours) {
    const gl = this.gl;
    for (const [name, data] of [["start", starts], ["end", ends], ["colour", colours]]) {
      gl.bindBuffer(gl.ARRAY_BUFFER, this.lineBuffers[name]);
      gl.bufferData(gl.ARRAY_BUFFER, data, gl.DYNAMIC_DRAW);
    }
    this.nSegments = colours.length / 3;
  }

  /** Size the drawing buffer to the canvas on screen; true if it changed. */
  resize() {
    const ratio = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(this.canvas.clientWidth * ratio));
    const h = Math.max(1, Math.round(this.canvas.clientHeight * ratio));
    if (this.canvas.width === w && this.canvas.height === h) return false;
    this.canvas.width = w;
    this.canvas.height = h;
    return true;
  }

  draw(camera) {
    const gl = this.gl;
    const w = this.canvas.width, h = this.canvas.height;
    gl.viewport(0, 0, w, h);
    gl.clearColor(1, 1, 1, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.enable(gl.CULL_FACE);
    const vp = camera.viewProjection(w, h);
    gl.useProgram(this.boxProgram);
    gl.uniformMatrix4fv(this.uniforms.box.vp, false, vp);
    gl.uniform3fv(this.uniforms.box.light, norm([-0.35, -0.55, 0.75]));
    gl.uniform1f(this.uniforms.box.alpha, 1);
    gl.bindVertexArray(this.boxes.vao);
    gl.drawArraysInstanced(gl.TRIANGLES, 0, 36, this.nBoxes);
    if (this.ghosts) {  // see-through over what is drawn, hiding nothing behind them
      gl.enable(gl.BLEND);
      gl.blendFuncSeparate(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA, gl.ZERO, gl.ONE);  // the canvas stays opaque
      gl.depthMask(false);
      gl.uniform1f(this.uniforms.box.alpha, this.ghostAlpha);
      gl.bindVertexArray(this.ghosts.vao);
      gl.drawArraysInstanced(gl.TRIANGLES, 0, 36, this.ghosts.n);
      gl.depthMask(true);
      gl.disable(gl.BLEND);
    }
    if (this.nSegments) {
      gl.disable(gl.CULL_FACE);  // a segment's quad faces either way, as the view turns
      gl.useProgram(this.lineProgram);
      gl.uniformMatrix4fv(this.uniforms.line.vp, false, vp);
      gl.uniform2f(this.uniforms.line.viewport, w / 2, h / 2);
      gl.uniform1f(this.uniforms.line.width, this.lineWidth * (window.devicePixelRatio || 1) / 2);
      gl.uniform1f(this.uniforms.line.alpha, 1);
      gl.bindVertexArray(this.lineVao);
      gl.drawArraysInstanced(gl.TRIANGLES, 0, 6, this.nSegments);
    }
    gl.bindVertexArray(null);
  }
}

RC.Camera = Camera;
RC.Renderer = Renderer;
})(window.RC);
