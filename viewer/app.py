"""ViewerApp: the 3D arena, timeline, vision beams, consoles and scoreboard on a viser server.

One playback state is shared by every browser connected to the server (viser's GUI is shared).
The static scene is built once; a frame of the match is then two array updates of one batched
mesh (every box of every body), the labels of the bodies that moved, and HTML or beams only
when what they show changed. Seeks never rebuild anything.
"""

from __future__ import annotations

from robocon.formats import text as html  # html.escape: markup escaped and bidi overrides neutralised
import math
import threading
import time

import numpy as np
import viser
from viser._messages import RunJavascriptMessage

from robocon.formats.records import BodyKind, RobotStatus
from robocon.formats.units import NS, TEAMS, team_name

from . import geometry as G
from . import links as L
from . import panels as P
from .compare import MatchPair, differences_html, divergence_title
from .model import MatchView

FPS = 30.0
DIFFERENCES_FRAMES = 16  # the Differences panel's "at the cursor" part is redone every 16 steps (0.25 s)
PLOT_STEPS = 400  # the score plot's cursor moves in steps of 1/400 of the timeline
# Playing fast, the Differences panel is redone as often in wall time as at 1x (4 times a second)
# and the score plot's cursor as at PLOT_PLAIN_SPEED (about 9 times a second): redone every frame
# at 16x, each cost about as much as the rest of the frame, for changes faster than anyone reads.
# Paused, both show the cursor's own time at once.
PLOT_PLAIN_SPEED = 4.0
PLOT_HEIGHT = 130
ALL_ROBOTS = "all robots"
LIVE_LAG_NS = 2 * NS  # a following cursor further behind the newest data catches up
DEFAULT_FOV = G.VIEW_FOV


class ViewerApp:
    """The viewer on `server`. `view` may be None (live mode, before the first second arrives);
    `set_view` gives it (new) data later without moving the cursor. With `pair` it plays two
    matches on match a's timeline (pair.a is the view): b's bodies as ghosts, both consoles and
    scores, the first divergence marked and explained."""

    def __init__(self, server: viser.ViserServer, title: str, view: MatchView | None = None, *,
                 live: bool = False, pair: MatchPair | None = None):
        self.server = server
        self.title = title
        self.pair = pair
        if pair is not None:
            view = pair.a
        self.live = live  # still following a file being recorded
        self.view: MatchView | None = None
        self.cursor = 0
        self.playing = False
        self.speed = 1.0
        self.loop = False
        self.following = live
        self.status_text = "waiting for the match to start\u2026" if live else ""
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._built_scene_key = None
        self._camera_mode: tuple = ("overview", None)
        self._last_tick = None
        self._reset_caches()
        self._overview_pose: dict[int, tuple] = {}
        position, look_at = G.overview_camera(6.0, 1.0, DEFAULT_FOV)
        server.initial_camera.position = position
        server.initial_camera.look_at = look_at
        server.initial_camera.up = (0.0, 0.0, 1.0)
        self._build_controls()
        if view is not None:
            self.set_view(view)
        self._thread = threading.Thread(target=self._play_loop, name="robocon-viewer-playback", daemon=True)
        self._thread.start()

    # -- lifecycle ---------------------------------------------------------------------------

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)

    def set_view(self, view: MatchView, *, final: bool | None = None) -> None:
        """Show `view` (a first or a longer read of the file). The cursor stays where it is unless
        the viewer follows the live end. `final=True` ends live mode."""
        with self._lock:
            first = self.view is None
            self.view = view
            if final:
                self.live = False
            key = (tuple((b.kind, b.ident) for b in view.bodies), tuple(view.zones))
            if key != self._built_scene_key:
                self._build_scene(view)
                self._build_match_controls(view)
                self._built_scene_key = key
            self._update_timeline_range(view)
            self.final_html.content = P.final_html(view)
            if first:
                self.cursor = view.end_ns if self.following else view.start_ns
                if self.live:
                    self.playing = True
            elif self.following and view.end_ns - self.cursor > LIVE_LAG_NS:
                self.cursor = view.end_ns - NS
            self.cursor = view.clamp(self.cursor)
            self.status_text = ""
            self._reset_caches(keep_scene=True)
            self._update_header()
            self._render()

    def _reset_caches(self, keep_scene: bool = False) -> None:
        self._shown_frame = None
        self._console_key: dict[int, tuple] = {}
        self._console_rows: dict = {}  # console -> (its view, {console_window key: HTML row})
        self._score_key = None
        self._banner_key = None
        self._ghost_frame = None
        self._differences_key = None
        self._time_key = None
        self._plot_key = None
        self._beam_key = None
        self._highlight_key = None
        if not keep_scene:
            self._label_pos = None
            self._crash_count = None  # no crash notices for what the first render already shows

    # -- controls ----------------------------------------------------------------------------

    def _build_controls(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="large", show_share_button=False)
        self.header = gui.add_html(self._header_html())
        self.banner_html = gui.add_html("", visible=False)
        with gui.add_folder("Timeline"):
            self.time_html = gui.add_html("")
            self.slider = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.01, initial_value=0.0)
            self.strip_html = gui.add_html("")
            self.play_button = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, hint="Space")
            self.step_buttons = gui.add_button_group("Step", ("\u22121 s", "\u22121 frame", "+1 frame", "+1 s"),
                                                     hint="\u2190 \u2192 one frame; Shift+\u2190 \u2192 one second")
            self.speed_dropdown = gui.add_dropdown("Speed", [P.speed_label(s) for s in P.SPEEDS],
                                                   initial_value=P.speed_label(1.0), hint="\u2191 \u2193")
            self.loop_checkbox = gui.add_checkbox("Loop", False)
            self.follow_checkbox = gui.add_checkbox("Follow live", self.following, visible=self.live,
                                                    hint="Show the newest time of a match being recorded (L)")
            self.goto_text = gui.add_text(L.GOTO_LABEL, "", hint="Type a time to go there; a click on a time in "
                                          "a list, on the event strip or on the score plot fills it in")
            parted = self.pair is not None and not self.pair.divergence.same
            self.divergence_button = gui.add_button("Jump to divergence", icon=viser.Icon.GIT_COMPARE, color="red",
                                                    visible=parted, hint="Where matches a and b first part (D)")
        with gui.add_folder("Score"):
            self.score_html = gui.add_html("")
            self.plot = gui.add_uplot((np.zeros(2), np.zeros(2)), ({}, {"label": "score"}), title=L.PLOT_TITLE,
                                      height=PLOT_HEIGHT, padding=P.PLOT_PADDING, legend={"show": False},
                                      cursor={"drag": {"x": False, "y": False}})
            self.recent_html = gui.add_html("")
        with gui.add_folder("Events"):
            self.robot_dropdown = gui.add_dropdown("Robot", ["all robots"], initial_value="all robots")
            self.kind_dropdown = gui.add_dropdown("Kind", list(P.KIND_LABELS), initial_value="any event")
            self.event_buttons = gui.add_button_group("Jump", ("\u25c0 previous", "next \u25b6"),
                                                      hint="P / N")
            self.event_html = gui.add_html("")
        with gui.add_folder("View"):
            self.beams_checkbox = gui.add_checkbox("Vision beams", True, hint="B")
            self.beams_dropdown = gui.add_dropdown("Beams of", ["no robot"], initial_value="no robot",
                                                   hint="One robot's see() (the robot chosen under Events or "
                                                        "for the camera), or every robot's")
            self.labels_checkbox = gui.add_checkbox("Labels", True)
            self.camera_dropdown = gui.add_dropdown("Camera", ["overview"], initial_value="overview")
            self.reset_button = gui.add_button("Reset view", icon=viser.Icon.HOME)
        # The final result has a panel of its own under the consoles, so that it is in sight
        # without scrolling, even on a laptop's screen.
        self.result_panel = gui.add_panel()
        self.differences_html = None
        if self.pair is not None:  # two matches: where they part comes first
            with self.result_panel.add_tab("Differences", viser.Icon.GIT_COMPARE):
                self.differences_html = gui.add_html("")
        with self.result_panel.add_tab("Final result", viser.Icon.TROPHY):
            self.final_html = gui.add_html("")

        self.slider.on_update(self._on_slider)
        self.play_button.on_click(lambda _: self.toggle_play())
        self.divergence_button.on_click(lambda _: self.jump_divergence())
        self.step_buttons.on_click(self._on_step)
        self.speed_dropdown.on_update(self._on_speed)
        self.loop_checkbox.on_update(self._on_loop)
        self.follow_checkbox.on_update(self._on_follow)
        self.goto_text.on_update(self._on_goto)
        self.event_buttons.on_click(self._on_event_button)
        self.robot_dropdown.on_update(self._on_event_filter)
        self.kind_dropdown.on_update(self._on_event_filter)
        self.beams_checkbox.on_update(lambda e: self._user(e) and self.redraw())
        self.beams_dropdown.on_update(lambda e: self._user(e) and self.redraw())
        self.labels_checkbox.on_update(self._on_labels)
        self.camera_dropdown.on_update(self._on_camera)
        self.reset_button.on_click(lambda e: self._overview(e.client))
        self.server.on_client_connect(self._on_connect)
        self._add_hotkeys()
        # The links' script (see links.py), with viser's own message for page scripts; viser keeps
        # it for every browser that connects later.
        self.server._websock_server.queue_message(RunJavascriptMessage(source=L.SCRIPT))

    def _add_hotkeys(self) -> None:
        gui = self.server.gui
        keys = [
            ("Play / pause", "space", None, lambda: self.toggle_play()),
            ("Next frame", "arrowright", None, lambda: self.step_frames(1)),
            ("Previous frame", "arrowleft", None, lambda: self.step_frames(-1)),
            ("One second on", "arrowright", "shift", lambda: self.step_seconds(1)),
            ("One second back", "arrowleft", "shift", lambda: self.step_seconds(-1)),
            ("Faster", "arrowup", None, lambda: self.change_speed(1)),
            ("Slower", "arrowdown", None, lambda: self.change_speed(-1)),
            ("Next event", "N", None, lambda: self.jump_event(1)),
            ("Previous event", "P", None, lambda: self.jump_event(-1)),
            ("Start of the match", "home", None, lambda: self.seek(self.view.start_ns if self.view else 0)),
            ("End of the match", "end", None, lambda: self.seek(self.view.end_ns if self.view else 0)),
            ("Toggle vision beams", "B", None, self._toggle_beams),
            ("Follow live", "L", None, lambda: self.set_following(True)),
        ]
        if self.pair is not None:
            keys.append(("Jump to where the matches part", "D", None, self.jump_divergence))
        self._commands = []
        for label, key, modifier, action in keys:
            command = gui.add_command(label, hotkey=key, modifier=modifier)
            command.on_trigger(lambda _e, action=action: action())
            self._commands.append(command)

    def _build_match_controls(self, view: MatchView) -> None:
        """The controls that depend on the match's robots: selectors and consoles."""
        robots = [f"robot {z} \u00b7 {r.program or ''}" for z, r in zip(view.zones, view.robots)]
        self._robot_options = {"all robots": None, **{label: z for label, z in zip(robots, view.zones)}}
        self.robot_dropdown.options = list(self._robot_options)
        self._camera_options = {"overview": ("overview", None)}
        for z in view.zones:
            self._camera_options[f"follow robot {z}"] = ("follow", z)
        for z in view.zones:
            self._camera_options[f"robot {z}'s camera"] = ("robot", z)
        self.camera_dropdown.options = list(self._camera_options)
        self.beams_dropdown.options = [f"robot {z}" for z in view.zones] + [ALL_ROBOTS]
        if self.beams_dropdown.value not in self.beams_dropdown.options:
            self.beams_dropdown.value = self.beams_dropdown.options[0]
        if getattr(self, "console_panel", None) is not None:
            self.console_panel.remove()
        self.console_panel = self.server.gui.add_panel()
        self.console_html: dict[int, viser.GuiHtmlHandle] = {}
        for z, r in zip(view.zones, view.robots):
            with self.console_panel.add_tab(f"Robot {z}" if self.pair is None else f"Robot {z} \u00b7 a"):
                self.console_html[z] = self.server.gui.add_html("")
        self.other_console_html: dict[int, viser.GuiHtmlHandle] = {}
        if self.pair is not None:  # match b's consoles, in tabs beside a's
            for z in self.pair.b.zones:
                with self.console_panel.add_tab(f"Robot {z} \u00b7 b"):
                    self.other_console_html[z] = self.server.gui.add_html("")
        self.server.gui.main_panel.dock_right()
        self.console_panel.dock_left()
        self.result_panel.dock_below(self.console_panel)
        self.console_panel.set_width(340)

    # -- callbacks ---------------------------------------------------------------------------

    @staticmethod
    def _user(event) -> bool:
        """Whether a GUI update came from a browser (not from the server setting the value)."""
        return event.client is not None

    def _on_connect(self, client: viser.ClientHandle) -> None:
        client.camera.on_update(self._on_client_camera)
        self._overview(client)

    def _on_slider(self, event) -> None:
        if not self._user(event):
            return
        self.seek(round(float(event.target.value) * NS))

    def _on_step(self, event) -> None:
        value = event.target.value
        if value.endswith("frame"):
            self.step_frames(-1 if value.startswith("\u2212") else 1)
        else:
            self.step_seconds(-1 if value.startswith("\u2212") else 1)

    def _on_speed(self, event) -> None:
        if self._user(event):
            with self._lock:
                self.speed = float(event.target.value.rstrip("x"))
                self._time_key = None
                self._render()

    def _on_loop(self, event) -> None:
        if self._user(event):
            self.loop = bool(event.target.value)

    def _on_follow(self, event) -> None:
        if self._user(event):
            self.set_following(bool(event.target.value))

    def _on_goto(self, event) -> None:
        if not self._user(event):
            return
        seconds = L.parse_goto(event.target.value)
        if seconds is None:
            return
        with self._lock:
            self._pause()
            self.seek(round(seconds * NS))

    def _on_event_filter(self, event) -> None:
        if self._user(event):
            with self._lock:
                zone, _ = self._event_filter()
                if zone is not None:
                    self._select_beams(zone)
                self._update_strip()
                self.redraw()

    def _select_beams(self, zone: int) -> None:
        """Show robot `zone`'s beams, unless every robot's are asked for."""
        if self.beams_dropdown.value != ALL_ROBOTS and f"robot {zone}" in self.beams_dropdown.options:
            self.beams_dropdown.value = f"robot {zone}"

    def _beams_zone(self) -> int | None:
        """The robot whose beams are shown (None: every robot's)."""
        value = self.beams_dropdown.value
        return None if value == ALL_ROBOTS else int(value.split()[-1])

    def _event_filter(self) -> tuple[int | None, str | None]:
        """(robot zone or None, kind or None) chosen in the Events folder."""
        zone = self._robot_options.get(self.robot_dropdown.value) if hasattr(self, "_robot_options") else None
        return zone, P.KIND_LABELS.get(self.kind_dropdown.value)

    def _on_event_button(self, event) -> None:
        self.jump_event(-1 if "previous" in event.target.value else 1)

    def _on_labels(self, event) -> None:
        if not self._user(event):
            return
        with self._lock:
            shown = bool(event.target.value)
            for handle in getattr(self, "_all_labels", []):
                handle.visible = shown
            self._label_pos = None
            self._render()

    def _on_camera(self, event) -> None:
        if not self._user(event):
            return
        with self._lock:
            mode = self._camera_options.get(event.target.value, ("overview", None))
            self._camera_mode = mode
            self._shown_frame = None  # place the camera now, even when paused
            self._beam_key = None
            if mode[1] is not None:
                self._select_beams(mode[1])
            if mode[0] != "robot" and self._camera_view is not None:
                self._camera_view.visible = False
            if mode[0] == "overview":
                for client in self.server.get_clients().values():
                    self._overview(client)
            self._render()

    def _toggle_beams(self) -> None:
        self.beams_checkbox.value = not self.beams_checkbox.value
        self.redraw()

    def _overview(self, client) -> None:
        """Put a browser's camera south of the arena, looking down, framing all of it."""
        if client is None:
            return
        with self._lock:
            size = float(self.view.scene.arena.size) if self.view else 6.0
            try:
                aspect = client.camera.aspect
            except (AssertionError, ZeroDivisionError):
                aspect = 1.0
            position, look_at = G.overview_camera(size, aspect, DEFAULT_FOV)
            self._overview_pose[client.client_id] = (position, aspect)
            with client.atomic():
                client.camera.up_direction = (0.0, 0.0, 1.0)
                client.camera.fov = DEFAULT_FOV
                client.camera.position = position
                client.camera.look_at = look_at

    def _on_client_camera(self, camera) -> None:
        """Refit the overview when a browser's canvas changes shape, unless its user moved the camera."""
        client = camera.client
        if self._camera_mode[0] == "robot":
            self._refit_camera_view(client)
            return
        placed = self._overview_pose.get(client.client_id)
        if placed is None or self._camera_mode[0] != "overview":
            return
        position, aspect = placed
        try:
            moved = float(np.abs(np.asarray(camera.position) - np.asarray(position)).max())
            new_aspect = camera.aspect
        except (AssertionError, ZeroDivisionError):
            return
        if moved < 1e-3 and abs(new_aspect - aspect) > 0.02 * aspect:
            self._overview(client)

    def _refit_camera_view(self, client) -> None:
        """Keep a robot-camera view showing the whole image when the browser's canvas changes shape."""
        with self._lock:
            v = self.view
            if v is None or self._camera_mode[0] != "robot":
                return
            rec = v.latest_see(self._camera_mode[1], self.cursor, window_ns=1 << 62)
            intr = rec.camera if rec is not None else G.DEFAULT_INTRINSICS
            try:
                fov = G.camera_view_fov(intr, client.camera.aspect)
            except (AssertionError, ZeroDivisionError):
                return
            if abs(fov - client.camera.fov) > 1e-4:
                client.camera.fov = fov

    # -- playback actions (thread-safe; each renders at once) --------------------------------

    def seek(self, t_ns: int) -> None:
        """Move the cursor to t (clamped to the recorded match) and show it."""
        with self._lock:
            if self.view is None:
                return
            self.cursor = self.view.clamp(t_ns)
            if self.live:
                self.following = self.cursor >= self.view.end_ns
                self.follow_checkbox.value = self.following
            self._render()

    def step_frames(self, n: int) -> None:
        with self._lock:
            if self.view is not None:
                self._pause()
                self.seek(self.view.step_frames(self.cursor, n))

    def step_seconds(self, seconds: float) -> None:
        with self._lock:
            if self.view is not None:
                self._pause()
                self.seek(self.view.step_seconds(self.cursor, seconds))

    def toggle_play(self) -> None:
        with self._lock:
            if self.playing:
                self._pause()
            else:
                if self.view is not None and self.cursor >= self.view.end_ns and not self.live:
                    self.cursor = self.view.start_ns  # play again from the start
                self.playing = True
                self._last_tick = None
            self._update_play_button()
            self._time_key = None
            self._render()

    def _pause(self) -> None:
        self.playing = False
        if self.following:
            self.following = False
            self.follow_checkbox.value = False
        self._update_play_button()

    def set_following(self, on: bool) -> None:
        with self._lock:
            if not self.live:
                return
            self.following = on
            self.follow_checkbox.value = on
            if on and self.view is not None:
                self.playing = True
                self._last_tick = None
                self.cursor = self.view.end_ns
            self._update_play_button()
            self._render()

    def change_speed(self, direction: int) -> None:
        with self._lock:
            k = min(range(len(P.SPEEDS)), key=lambda i: abs(P.SPEEDS[i] - self.speed))
            self.speed = P.SPEEDS[min(max(k + direction, 0), len(P.SPEEDS) - 1)]
            self.speed_dropdown.value = P.speed_label(self.speed)
            self._time_key = None
            self._render()

    def jump_event(self, direction: int) -> None:
        """Jump to the next (direction > 0) or previous event of the selected robot and kind."""
        with self._lock:
            if self.view is None:
                return
            zone, kind = self._event_filter()
            t = (self.view.next_mark if direction > 0 else self.view.prev_mark)(self.cursor, zone, kind)
            if t is None:
                self.event_html.content = "<div style='color:#888'>no %s event%s</div>" % (
                    "later" if direction > 0 else "earlier", "" if zone is None else f" for robot {zone}")
                return
            self._pause()
            self.seek(t)
            marks = self.view.marks_at(t, zone, kind)
            rows = "".join(f"<div>{html.escape(m.text)}</div>" for m in marks[:6])
            more = f"<div style='color:#888'>\u2026 and {len(marks) - 6} more</div>" if len(marks) > 6 else ""
            self.event_html.content = (f"<div style='font-size:0.85em'><b>{P.seconds(t)} s</b>{rows}{more}</div>")

    def jump_divergence(self) -> None:
        """Go to the first moment matches a and b part (two matches only)."""
        with self._lock:
            if self.pair is None or self.pair.divergence_ns is None:
                return
            self._pause()
            self.seek(self.pair.divergence_ns)

    def redraw(self) -> None:
        with self._lock:
            self._beam_key = self._highlight_key = None
            self._render()

    def _update_play_button(self) -> None:
        self.play_button.label = "Pause" if self.playing else "Play"
        self.play_button.icon = viser.Icon.PLAYER_PAUSE if self.playing else viser.Icon.PLAYER_PLAY

    def _play_loop(self) -> None:
        period = 1.0 / FPS
        while not self._stop.wait(period):
            with self._lock:
                if not self.playing or self.view is None:
                    self._last_tick = None
                    continue
                now = time.monotonic()
                dt = 0.0 if self._last_tick is None else now - self._last_tick
                self._last_tick = now
                self.advance(dt)

    def advance(self, wall_seconds: float) -> None:
        """Move a playing cursor on by wall_seconds x speed and show it (the playback tick)."""
        with self._lock:
            v = self.view
            if v is None:
                return
            t = self.cursor + round(wall_seconds * self.speed * NS)
            if t >= v.end_ns:
                if self.live:
                    t = v.end_ns
                    if not self.following:
                        self.following = True
                        self.follow_checkbox.value = True
                elif self.loop:
                    t = v.start_ns
                else:
                    t = v.end_ns
                    self.playing = False
                    self._update_play_button()
            self.cursor = t
            self._render()

    # -- scene -------------------------------------------------------------------------------

    def _build_scene(self, view: MatchView) -> None:
        scene = self.server.scene
        scene.reset()
        arena = view.scene.arena
        for box in G.arena_boxes(arena):
            scene.add_box(f"/arena/{box.name}", color=box.colour, dimensions=box.size, position=box.position,
                          cast_shadow=box.shadow)
        cube_v, cube_f = G.unit_cube()
        # Wall markers: a white square and its black body per marker; borders turn green when seen.
        self._marker_codes, mpos, mwxyz, mscale = G.wall_marker_instances(arena)
        self._markers = None
        self._all_labels = []
        shown = bool(self.labels_checkbox.value)
        if len(self._marker_codes):
            self._markers = scene.add_batched_meshes_simple(
                "/arena/markers", cube_v, cube_f, mwxyz, mpos, batched_scales=mscale,
                batched_colors=G.wall_marker_colours(self._marker_codes, frozenset()), lod="off",
                cast_shadow=False, flat_shading=True)
            for k in arena.wall_markers:
                c = np.asarray(k.centre, np.float64)
                n = np.array([float(k.normal[0]), float(k.normal[1]), 0.0])
                p = c + 0.03 * n + (0, 0, 0.2)
                self._all_labels.append(scene.add_label(f"/arena/marker_labels/{k.code}", str(k.code),
                                                        position=tuple(p), font_screen_scale=0.7,
                                                        anchor="bottom-center", visible=shown))
        # Every box of every body: one batched mesh.
        self._sent: dict[int, tuple] = {}  # id(mesh) -> (positions, wxyzs) last sent (_send_changed)
        self._inst = G.build_instances(view.scene)
        n = len(self._inst)
        self._positions = np.zeros((n, 3), np.float32)
        self._wxyzs = np.zeros((n, 4), np.float32)
        self._wxyzs[:, 0] = 1.0
        self._bodies_mesh = scene.add_batched_meshes_simple(
            "/bodies", cube_v, cube_f, self._wxyzs, self._positions,
            batched_scales=self._inst.scales_with_halos(frozenset()), batched_colors=self._inst.colour,
            lod="off", flat_shading=True)
        # A label per body.
        self._label_height = G.label_anchor_heights(view.scene)
        self._labels = []
        for b, body in enumerate(view.bodies):
            text = f"robot {body.ident}" if body.kind == BodyKind.ROBOT else str(body.ident)
            handle = scene.add_label(f"/body_labels/{b}", text, position=(0.0, 0.0, G.HIDDEN_Z),
                                     font_screen_scale=0.85 if body.kind == BodyKind.ROBOT else 0.65,
                                     anchor="bottom-center", visible=shown)
            self._labels.append(handle)
        self._all_labels += self._labels
        self._label_pos = None
        # Match b's bodies: the same boxes, see-through, over a's.
        self._ghosts = None
        if self.pair is not None and self.pair.b.bodies:
            self._ghost_inst = G.build_instances(self.pair.b.scene)
            m = len(self._ghost_inst)
            self._ghost_positions = np.zeros((m, 3), np.float32)
            self._ghost_wxyzs = np.zeros((m, 4), np.float32)
            self._ghost_wxyzs[:, 0] = 1.0
            self._ghosts = scene.add_batched_meshes_simple(
                "/ghosts", cube_v, cube_f, self._ghost_wxyzs, self._ghost_positions,
                batched_scales=self._ghost_inst.scales_with_halos(frozenset()), batched_colors=self._ghost_inst.colour,
                opacity=G.GHOST_OPACITY, lod="off", flat_shading=True, cast_shadow=False, receive_shadow=False)
        # Vision beams: one line-segment node, rebuilt when the see() records shown change.
        self._beams = None
        self._camera_view = self._camera_view_outlines = self._camera_view_key = None
        self._reject_labels: list = []
        self._reject_shown: list = []  # (text, position) each label shows, None when hidden

    def _render(self) -> None:
        """Show the state at the cursor: send only what changed since the last render."""
        v = self.view
        if v is None:
            return
        t = self.cursor
        with self.server.atomic():
            if v.n_frames:
                f = v.frame_at(t)
                if f != self._shown_frame:
                    self._shown_frame = f
                    poses = v.poses[f]
                    self._inst.place(poses, self._positions, self._wxyzs)
                    self._send_changed(self._bodies_mesh, self._positions, self._wxyzs)
                    self._place_labels(poses)
                    if self._camera_mode[0] != "overview":
                        self._place_cameras(v, poses)
            if self.pair is not None:
                self._render_other(self.pair, t)
            self._render_vision(v, t)
            self._render_time(v, t)
            self._render_consoles(v, t)
            self._render_score(v, t)
            self._render_banner(v, t)

    def _send_changed(self, mesh, positions: np.ndarray, wxyzs: np.ndarray) -> None:
        """Give a batched mesh its instances' positions and rotations, each only if it changed
        since it was last sent (no body turns while all drive straight, none moves at the end)."""
        sent = self._sent.get(id(mesh))
        if sent is None or not np.array_equal(sent[0], positions):
            mesh.batched_positions = positions
        if sent is None or not np.array_equal(sent[1], wxyzs):
            mesh.batched_wxyzs = wxyzs
        self._sent[id(mesh)] = (positions.copy(), wxyzs.copy())

    def _stride(self, plain: float) -> int:
        """How many times fewer a part shown at `plain` speed and faster is redone while playing:
        as often in wall time as at that speed (1 when paused or slower)."""
        return max(1, int(self.speed / plain)) if self.playing else 1

    def _render_other(self, pair: MatchPair, t: int) -> None:
        """Match b at the cursor: its bodies as ghosts, its consoles, the Differences panel."""
        b = pair.b
        if self._ghosts is not None and b.n_frames:
            g = b.frame_at(t)
            if g != self._ghost_frame:
                self._ghost_frame = g
                self._ghost_inst.place(b.poses[g], self._ghost_positions, self._ghost_wxyzs)
                self._send_changed(self._ghosts, self._ghost_positions, self._ghost_wxyzs)
        for z, handle in self.other_console_html.items():
            state = b.robot_state(z, t)
            key = ("b", b.console_count(z, t), state.status)
            if self._console_key.get(("b", z)) != key:
                self._console_key[("b", z)] = key
                handle.content = self._console_html(b, z, t, state, ("b", z))
        every = DIFFERENCES_FRAMES * self._stride(1.0)
        key = (every, self.view.frame_at(t) // every, b.frame_at(t) // every)
        if self.differences_html is not None and key != self._differences_key:
            self._differences_key = key
            self.differences_html.content = differences_html(pair, t)

    def _place_labels(self, poses: np.ndarray) -> None:
        if not self.labels_checkbox.value:
            return
        new = np.empty((len(self._labels), 3), np.float64)
        new[:, :2] = poses[:, :2]
        new[:, 2] = self._label_height
        missing = np.isnan(new).any(axis=1)
        new[missing] = (0.0, 0.0, G.HIDDEN_Z)
        old = self._label_pos
        moved = range(len(new)) if old is None else np.flatnonzero(np.abs(new - old).max(axis=1) > 0.002).tolist()
        for b in moved:
            self._labels[b].position = tuple(new[b])
        if old is None:
            self._label_pos = new
        else:
            old[moved] = new[moved]

    def _place_cameras(self, v: MatchView, poses: np.ndarray) -> None:
        mode, zone = self._camera_mode
        b = next((i for i, body in enumerate(v.bodies) if body.kind == BodyKind.ROBOT and body.ident == zone), None)
        if b is None or np.isnan(poses[b]).any():
            return
        robot = v.scene.robot(zone)
        if mode == "follow":
            position, look_at = G.follow_camera(poses[b])
            fov = DEFAULT_FOV
        else:
            pos, heading, pitch = G.robot_camera(poses[b], robot.camera if robot is not None else None)
            forward, _, _ = G.camera_axes(heading, pitch)
            rec = v.latest_see(zone, self.cursor, window_ns=1 << 62)
            intr = rec.camera if rec is not None else G.DEFAULT_INTRINSICS
            position, look_at, fov = tuple(pos), tuple(pos + forward), None
            self._show_camera_view(intr, pos, G.camera_wxyz(heading, pitch))
        for client in self.server.get_clients().values():
            cam = client.camera
            cam.up_direction = (0.0, 0.0, 1.0)
            if fov is None:  # the whole image, at its own aspect, whatever the canvas's shape
                try:
                    aspect = cam.aspect
                except (AssertionError, ZeroDivisionError):
                    aspect = 4 / 3
                cam.fov = G.camera_view_fov(intr, aspect)
            else:
                cam.fov = fov
            cam.position = position
            cam.look_at = look_at

    def _show_camera_view(self, intr, position, wxyz) -> None:
        """The robot-camera view's image frame (its border, and a shade over what lies outside it)
        at the camera's pose; rebuilt when the image's size or focal lengths change."""
        key = (int(intr.width), int(intr.height), float(intr.fx), float(intr.fy))
        scene = self.server.scene
        if key != self._camera_view_key:
            self._camera_view_key = key
            segs, verts, faces = G.image_frame(intr)
            self._camera_view = scene.add_frame("/camera_view", show_axes=False, position=tuple(position),
                                                wxyz=wxyz)
            scene.add_line_segments("/camera_view/frame", segs, G.FRAME_COLOUR, thickness=2.0,
                                    thickness_units="screen")
            scene.add_mesh_simple("/camera_view/mask", verts, faces, color=G.MASK_COLOUR, opacity=G.MASK_OPACITY,
                                  side="double", cast_shadow=False, receive_shadow=False)
            self._camera_view_outlines = None
        else:
            self._camera_view.position = tuple(position)
            self._camera_view.wxyz = wxyz
            self._camera_view.visible = True

    def _render_vision(self, v: MatchView, t: int) -> None:
        on = bool(self.beams_checkbox.value)
        chosen = self._beams_zone()
        zones = v.zones if chosen is None else [chosen]
        # In a robot's own camera view its beams would start at the eye: its frustum and lines are
        # left out, and the markers it returned are outlined in its image instead.
        own = self._camera_mode[1] if self._camera_mode[0] == "robot" else None
        recs = [r for r in (v.latest_see(z, t) for z in zones if z != own) if r is not None] if on else []
        own_rec = v.latest_see(own, t) if on and own is not None and own in zones else None
        # Playing faster than 2x, a robot's see() records follow each other faster than anyone can
        # read their rejection labels: show the beams and crosses, and the labels when slow or paused.
        readable = not (self.playing and self.speed > 2)
        key = (tuple(id(r) for r in recs), id(own_rec), readable)
        if key != self._beam_key:
            self._beam_key = key
            segs, cols = G.beam_segments(recs)
            if own_rec is not None:
                own_segs, own_cols = G.beam_segments([own_rec], from_camera=False)
                segs, cols = np.concatenate([segs, own_segs]), np.concatenate([cols, own_cols])
            self._beams = self._show_segments(self._beams, "/beams/lines", segs, cols, thickness=0.008)
            self._render_outlines(own_rec)
            shown_recs = recs + ([own_rec] if own_rec is not None else [])
            labels = G.rejected_labels(shown_recs, v.bodies, v.min_pixels,
                                       robot_names=len({r.zone for r in shown_recs}) > 1) if readable else []
            while len(self._reject_labels) < len(labels):
                self._reject_labels.append(self.server.scene.add_label(
                    f"/beams/rejected/{len(self._reject_labels)}", "", font_screen_scale=0.6,
                    anchor="bottom-center", visible=False))
                self._reject_shown.append(None)
            for k, (text, pos) in enumerate(labels):
                shown = ("\n".join("\u2717 " + line for line in text.split("\n")), tuple(pos))
                if self._reject_shown[k] != shown:
                    handle = self._reject_labels[k]
                    if self._reject_shown[k] is None or self._reject_shown[k][0] != shown[0]:
                        handle.text = shown[0]
                    if self._reject_shown[k] is None or self._reject_shown[k][1] != shown[1]:
                        handle.position = pos
                    if self._reject_shown[k] is None:
                        handle.visible = True
                    self._reject_shown[k] = shown
            for k in range(len(labels), len(self._reject_labels)):
                if self._reject_shown[k] is not None:
                    self._reject_labels[k].visible = False
                    self._reject_shown[k] = None
        codes, bodies = v.seen_recently(t) if on else (frozenset(), frozenset())
        if (codes, bodies) != self._highlight_key:
            # Each array is sent only when what it shows changed: the markers' colours when the
            # codes seen did, the halos (the bodies' scales) when the tokens seen did.
            old_codes, old_bodies = self._highlight_key or (None, None)
            self._highlight_key = (codes, bodies)
            if self._markers is not None and codes != old_codes:
                self._markers.batched_colors = G.wall_marker_colours(self._marker_codes, codes)
            if bodies != old_bodies:
                self._bodies_mesh.batched_scales = self._inst.scales_with_halos(bodies)

    def _show_segments(self, handle, name: str, segs: np.ndarray, colours, **options):
        """Show line segments at `name`: the node is made once and then given new points and colours
        (a new node per see() cost a millisecond a time at 16x, mostly viser making its handle);
        with no segments it is hidden. Returns the node's handle (None until there is one)."""
        if not len(segs):
            if handle is not None:
                handle.visible = False
            return handle
        if handle is None:
            return self.server.scene.add_line_segments(name, segs, colours, **options)
        handle.points = segs
        handle.colors = colours
        handle.visible = True
        return handle

    def _render_outlines(self, rec) -> None:
        """Outline in the robot-camera view's image every marker its see() returned."""
        if self._camera_view is None:
            return
        segs = G.image_outlines(rec) if rec is not None else np.zeros((0, 2, 3), np.float32)
        self._camera_view_outlines = self._show_segments(
            self._camera_view_outlines, "/camera_view/outlines", segs, G._rgb8(G.SEEN_COLOUR), thickness=2.0,
            thickness_units="screen")

    def _render_time(self, v: MatchView, t: int) -> None:
        key = (t, self.playing, self.speed, self.live, self.following, v.end_ns)
        if key == self._time_key:
            return
        self._time_key = key
        state = "playing" if self.playing else "paused"
        live = ""
        if self.live:
            live = (" &nbsp;<span style='color:#e03131;font-weight:bold'>\u25cf LIVE</span>" if self.following
                    else " &nbsp;<span style='color:#888'>live (not following)</span>")
        self.time_html.content = (
            f"<div style='font-size:1.05em'><b>{t / NS:.2f} s</b> / {v.end_ns / NS:.2f} s"
            f" &nbsp;<span style='color:#888'>frame {v.frame_at(t)} \u00b7 {state} \u00b7 "
            f"{P.speed_label(self.speed)}</span>{live}</div>")
        self.slider.value = round(t / NS, 2)
        self._render_plot_cursor(v, t)

    def _render_plot_cursor(self, v: MatchView, t: int) -> None:
        lo, hi = self._score_plot.x_range
        step = max(round((hi - lo) * NS / PLOT_STEPS), 1) * self._stride(PLOT_PLAIN_SPEED)
        key = (id(self._score_plot), step, (t - round(lo * NS)) // step)
        if key != self._plot_key:
            self._plot_key = key
            self.plot.data = self._score_plot.data(t)

    def _update_timeline_range(self, v: MatchView) -> None:
        lo, hi = v.start_ns / NS, max(v.end_ns / NS, v.start_ns / NS + 0.01)
        self.slider.min = lo
        self.slider.max = hi
        step = 30 if hi > 60 else 10 if hi > 20 else 1 if hi > 1 else 0.1
        marks = [round(s, 2) for s in np.arange(math.ceil(lo / step) * step, hi + 1e-9, step).tolist()]
        self.slider.marks = tuple((m, f"{m:g}") for m in marks)
        self._update_strip()
        self._score_plot = P.ScorePlot([v] if self.pair is None else [v, self.pair.b])
        self._plot_key = None
        series = [{}]
        for k in range(len(self._score_plot.columns)):
            which, team = divmod(k, len(TEAMS))  # match b's teams after a's, dashed
            series.append({"label": team_name(team) + (" (b)" if which else ""), "width": 2 if not which else 1.5,
                           "stroke": P.css_rgb(G.team_colour(team)), "points": {"show": False},
                           **({"dash": [5, 4]} if which else {})})
        series.append({"label": "now", "stroke": "#e03131", "width": 1.5, "points": {"show": False}})
        with self.server.atomic():
            self.plot.series = tuple(series)
            self.plot.scales = {"x": {"time": False, "range": self._score_plot.x_range},
                                "y": {"range": self._score_plot.y_range}}
            self.plot.axes = ({"size": 22}, {"size": P.PLOT_AXIS})
            self.plot.data = self._score_plot.data(self.cursor)

    def _update_strip(self) -> None:
        v = self.view
        if v is None:
            return
        zone, kind = self._event_filter()
        parted = self.pair.divergence_ns if self.pair is not None else None
        self.strip_html.content = P.strip_html(v, v.start_ns, max(v.end_ns, v.start_ns + 1), zone, kind,
                                               divergence_ns=parted,
                                               divergence_text=divergence_title(self.pair) if self.pair else "")

    def _render_consoles(self, v: MatchView, t: int) -> None:
        crashes = v.crashes_upto(t)
        if self._crash_count is not None and len(crashes) > self._crash_count:
            for e in crashes[self._crash_count:]:
                state = v.robot_state(e.zone, t)
                for client in self.server.get_clients().values():
                    client.add_notification(f"Robot {e.zone} crashed at {P.seconds(e.t_ns)} s", state.detail,
                                            color="red", auto_close_seconds=8.0)
        self._crash_count = len(crashes)
        for z in v.zones:
            handle = self.console_html.get(z)
            if handle is None:
                continue
            n = v.console_count(z, t)
            state = v.robot_state(z, t)
            key = (n, state.status)
            if self._console_key.get(z) == key:
                continue
            self._console_key[z] = key
            handle.content = self._console_html(v, z, t, state)

    def _console_rows_html(self, v: MatchView, zone: int, t: int, console) -> tuple[list[str], int]:
        """(the HTML rows of the console lines shown at t, how many lines there are). A row is made
        once and kept while it is shown in that `console` (a's robot zone or ("b", zone)), so that
        playing on renders only the lines printed since (at 16x a console changes every few frames
        and would decode and escape 200 lines each time)."""
        keys, n = v.console_window(zone, t, P.CONSOLE_LINES)
        view, made = self._console_rows.get(console, (None, {}))
        if view is not v:
            made = {}
        rows = {}
        for k in keys:
            row = made.get(k)
            if row is None:
                line = v.console_entry(k)
                where = (f"<span style='color:#6cb6ff'>{html.escape(line.where)}</span> " if line.where else "")
                row = (f"<div style='{P.STREAM_STYLE.get(line.stream, '')}'><span style='color:#7d8590'>"
                       f"{P.seconds(line.t_ns)}</span> {where}{html.escape(line.text)}</div>")
            rows[k] = row
        self._console_rows[console] = (v, rows)
        return list(rows.values()), n

    def _console_html(self, v: MatchView, zone: int, t: int, state, console=None) -> str:
        """Robot `zone`'s console at t; `console` names the panel it is shown in (default: a's)."""
        lines, n = self._console_rows_html(v, zone, t, zone if console is None else console)
        colour = P.css_rgb(G.team_colour(zone))
        status_colour = {RobotStatus.CRASHED: "#e03131", RobotStatus.FINISHED: "#2f9e44"}.get(state.status, "#555")
        detail = f" ({html.escape(state.detail)})" if state.status == RobotStatus.FINISHED else ""
        parts = [f"<div style='font-size:0.9em;margin-bottom:4px'>"
                 f"<span style='display:inline-block;width:10px;height:10px;background:{colour};"
                 f"border-radius:2px;margin-right:6px'></span><b>robot {zone}</b> \u00b7 "
                 f"{html.escape(state.program)} \u00b7 <span style='color:{status_colour};font-weight:bold'>"
                 f"{state.status}</span>{detail}"
                 f" \u00b7 {n} line{'s' if n != 1 else ''}</div>"]
        if state.status == RobotStatus.CRASHED:
            trace = state.error.traceback if state.error is not None else ""
            parts.append(
                "<div style='background:#ffe3e3;border:2px solid #e03131;border-radius:4px;padding:6px;"
                "margin-bottom:6px;color:#c92a2a'>"
                f"<b>\u26a0 crashed at {P.seconds(state.error_t_ns)} s: {html.escape(state.detail)}</b>"
                + (f"<pre style='margin:4px 0 0;white-space:pre-wrap;font-size:0.85em;color:#862e2e'>"
                   f"{html.escape(trace.rstrip())}</pre>" if trace else "")
                + "</div>")
        rows = []
        if n > len(lines):
            rows.append(f"<div style='color:#888'>\u2026 {n - len(lines)} earlier lines</div>")
        rows += lines
        if not rows:
            rows.append("<div style='color:#7d8590'>(nothing printed yet)</div>")
        parts.append(
            "<div style='display:flex;flex-direction:column-reverse;"
            f"height:calc(50vh - {'270' if state.status == RobotStatus.CRASHED else '110'}px);min-height:120px;"
            "overflow-y:auto;background:#15181c;border-radius:4px;padding:6px;font-family:ui-monospace,"
            "Menlo,Consolas,monospace;font-size:11.5px;line-height:1.35;white-space:pre-wrap;"
            "overflow-wrap:break-word'><div>" + "".join(rows) + "</div></div>")
        return "".join(parts)

    def _render_banner(self, v: MatchView, t: int) -> None:
        over = t >= v.end_ns and not self.live and v.n_frames > 0
        key = (over, id(v))
        if key == self._banner_key:
            return
        self._banner_key = key
        if over:
            self.banner_html.content = P.banner_html(v, self.pair.b if self.pair is not None else None)
        self.banner_html.visible = over

    def _render_score(self, v: MatchView, t: int) -> None:
        scores = v.score_at(t)
        other = self.pair.b.score_at(t) if self.pair is not None else None
        recent = v.score_events_upto(t, P.RECENT_SCORE_EVENTS)
        key = (tuple(sorted(scores.items())), other and tuple(sorted(other.items())), tuple(id(e) for e in recent))
        if key == self._score_key:
            return
        self._score_key = key
        self.score_html.content = P.score_html(v, scores, other)
        self.recent_html.content = P.recent_html(recent)

    # -- header ------------------------------------------------------------------------------

    def set_status(self, text: str) -> None:
        """A one-line status under the title (live mode: waiting, recording, finished)."""
        with self._lock:
            self.status_text = text
            self._update_header()

    def _update_header(self) -> None:
        self.header.content = self._header_html()

    def _header_html(self) -> str:
        parts = [f"<div style='font-weight:bold;font-size:1.05em'>{html.escape(self.title)}</div>"]
        if self.status_text:
            parts.append(f"<div style='color:#666'>{html.escape(self.status_text)}</div>")
        for notice in (self.view.notices(cut_off=not self.live) if self.view is not None else []):
            parts.append(P.notice_html(notice))
        return "".join(parts)
