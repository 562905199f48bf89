"""One whole match: configs in, a match file out (SPEC 6 and 7).

`run_match()` builds the world and the robots, runs the programs and the physics step by step in
simulated time, scores, and writes everything to the match file. It is a function of its inputs:
the same MatchConfig and programs give a byte-identical file.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import importlib.metadata
import math
import os
import platform
import random
import struct
import time
from pathlib import Path
from typing import Callable

import numpy as np
import pymunk

import robocon
from robocon.engine import arena as arena_geometry
from robocon.engine import isolation, scoring, vision
from robocon.engine.config import MatchConfig, to_dict
from robocon.engine.memory import MemoryShares
from robocon.engine.patches import patched
from robocon.engine.physics import World
from robocon.engine.process import DataFiles
from robocon.engine.sandbox import Program
from robocon.engine.scheduler import Backstop, Costs, RobotContext, Scheduler
from robocon.formats.records import (Abort, Arena, Body, BodyKind, CameraMount, EventKind, Recording, Result,
                                     RobotOutcome, Scene, SceneRobot, SeeCamera, SeeRecord, Status, WallMarker,
                                     Zone)
from robocon.formats.units import EPOCH_NS, NS, STEP_NS, STEPS_PER_SECOND, TEAM_NAMES, TEAMS
from robocon.formats.writer import MatchWriter

_wall, _sleep = time.perf_counter, time.sleep   # real time, for pacing only: bound before patching
SCORE_EVERY = 16                   # steps: the live score every 0.25 s


class _Recorder:
    """The sink robots write to: everything goes to the match file; printed lines are also
    queued for `on_print`, which the engine calls between turns, outside any robot. It writes
    under the engine's memory cap (`engine`), so a robot at the end of its memory share cannot
    stop a record half-way."""

    def __init__(self, writer: MatchWriter, on_print, engine=contextlib.nullcontext()):
        self.writer = writer
        self.on_print = on_print
        self.pending = []
        self.engine = engine

    def log(self, t, zone, stream, text, file, line):
        with self.engine:
            self.writer.log(t, zone, stream, text, file, line)
            if self.on_print is not None:
                self.pending.append((t, zone, stream, text))

    def deliver(self):
        pending, self.pending = self.pending, []
        self.on_print(pending)

    def event(self, t, zone, kind, **fields):
        with self.engine:
            self.writer.event(t, zone, kind, **fields)

    def source(self, t, zone, path, text, python=None):
        with self.engine:
            self.writer.source(t, zone, path, text, python)

    def file(self, t, zone, path, value):
        with self.engine:
            self.writer.file(t, zone, path, value)


def source_name(match: MatchConfig, program_path: Path) -> str:
    """A program's path relative to the match's base folder, in POSIX form: what the log shows."""
    return os.path.relpath(program_path, match.base_dir).replace(os.sep, "/")


def runtime_versions() -> dict[str, str]:
    """The versions besides robocon's that decide a match file's bytes: Python (its float
    arithmetic, e.g. sum() changed in 3.12), pymunk and numpy (physics and maths), and fissix
    (which translates Python 2 programs). Every match file records them in its inputs."""
    return {"python": platform.python_version(), "pymunk": pymunk.version, "numpy": np.__version__,
            "fissix": _version("fissix")}


def _version(distribution: str) -> str:
    """An installed distribution's version, or "none"."""
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return "none"


def robot_streams(seed: int, zone: int):
    """A robot's independent seeded streams: its program's `random`, the simulator's noise
    (motor offsets, pixel and corner noise), and the entropy of its program's numpy.random.
    Derived from the seed and zone only, so adding a robot never changes another's."""
    program = random.Random(f"robocon:{seed}:zone{zone}:program")
    noise = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed % 2**64, zone, 0x5EED])))
    numpy_seed = (seed % 2**64, zone, 0xA11CE)
    return program, noise, numpy_seed


def placed_start(seed: int, zone: int, config, arena):
    """The robot's config with the start pose it really has: put down by hand, off the configured
    pose by a seeded uniform amount within +-jitter_xy in x and y and +-jitter_heading, from a
    stream of its own (seed and zone only). Never through a wall: a jitter that would put the
    body past one moves it back in."""
    start = config.start
    if not (start.jitter_xy or start.jitter_heading):
        return config
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed % 2**64, zone, 0x57A27])))
    dx, dy = rng.uniform(-start.jitter_xy, start.jitter_xy, size=2) if start.jitter_xy else (0.0, 0.0)
    dh = rng.uniform(-start.jitter_heading, start.jitter_heading) if start.jitter_heading else 0.0
    x, y, heading = start.x + float(dx), start.y + float(dy), start.heading + float(dh)
    # The body's reach from its centre along the zone's x (into the arena) and y (along the wall).
    th = math.radians(heading)
    half_l, half_w = config.body.length / 2, config.body.width / 2
    reach_x = half_l * abs(math.cos(th)) + half_w * abs(math.sin(th))
    reach_y = half_l * abs(math.sin(th)) + half_w * abs(math.cos(th))
    half = arena.size / 2
    x = min(max(x, reach_x), arena.size - reach_x)
    y = min(max(y, -half + reach_y), half - reach_y)
    return dataclasses.replace(config, start=dataclasses.replace(start, x=x, y=y, heading=heading))


def scene_description(match: MatchConfig, world: World) -> Scene:
    """The static scene and the list of moving bodies, for the viewer (which never simulates)."""
    a = match.arena
    return Scene(
        arena=Arena(
            size=a.size,
            zones=tuple(Zone(z, arena_geometry.zone_rect(a, z), TEAM_NAMES[z]) for z in TEAMS),
            wall_markers=tuple(WallMarker(m.code, m.centre, m.normal, m.size)
                               for m in arena_geometry.wall_markers(a)),
            token_marker=a.token_marker,
        ),
        bodies=tuple(Body(b.kind, b.ident, b.length, b.width, b.height) for b in world.bodies),
        robots=tuple(
            SceneRobot(r.zone, r.program, CameraMount(r.config.camera.height, r.config.camera.forward,
                                                      r.config.camera.pitch))
            for r in match.robots
        ),
    )


def _state_hash(world: World, contexts) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(world.poses()).tobytes())
    h.update(np.ascontiguousarray(world.velocities()).tobytes())
    for ctx in contexts:
        h.update(struct.pack("<qdd", ctx.clock, *ctx.motors))
    return h.hexdigest()


def run_match(
    match: MatchConfig,
    output: str | Path,
    *,
    on_print: Callable[[list[tuple[int, int, str, str]]], None] | None = None,
    on_progress: Callable[[float, float], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    wall_limit: float = 10.0,
    heartbeat=None,
    pace: float | None = None,
    recorded_files: dict | None = None,
    mcap=None,
    memory_limit: int | None = None,
) -> Recording:
    """Simulate `match` and write its file to `output` (through `output.partial`).

    on_print(lines) gets the lines printed during each step, as (t_ns, zone, stream, text),
    between turns; on_progress(done, total) is called every simulated second; should_stop() is
    polled every step (Ctrl-C). heartbeat: see Scheduler. pace: run at this many times real
    time instead of as fast as possible (the live viewer); it never changes the file.
    recorded_files: the data files a match file holds (path -> bytes, or a folder's names), for a
    re-simulation: the programs then read those, never the disk. mcap: write through this
    instead of a file (see MatchWriter; the supervised child streams the file this way).
    memory_limit: bytes the robots may allocate, an equal share each, enforced in each robot's
    turns (engine/memory.py); None: no limit.
    """
    writer = MatchWriter(output, mcap=mcap)
    try:
        return _run(match, writer, on_print, on_progress, should_stop, wall_limit, heartbeat, pace,
                    recorded_files, MemoryShares(memory_limit, [r.zone for r in match.robots]))
    except BaseException:
        writer.close_partial()
        raise


def _run(match, writer, on_print, on_progress, should_stop, wall_limit, heartbeat, pace, recorded_files, memory):
    c = match.cpu
    costs = Costs.from_microseconds(c.loop, c.clock, c.print, c.api, c.sleep)
    recorder = _Recorder(writer, on_print, memory.engine)
    writer.inputs({
        "version": robocon.__version__,
        # What else decides the numbers: a file re-simulated under other versions may differ.
        "runtime": runtime_versions(),
        "seed": match.seed,
        "config": to_dict(match),
        "files": dict(match.files),
    })
    world = World(match.arena, [(r.zone, placed_start(match.seed, r.zone, r.config, match.arena))
                                for r in match.robots])
    writer.scene(scene_description(match, world))
    for note in match.warnings:
        writer.event(0, None, EventKind.WARNING, message=note)

    contexts, offsets = [], []
    for entry in match.robots:
        program_rng, noise, numpy_seed = robot_streams(match.seed, entry.zone)
        noise_level = entry.config.drive.motor_noise
        offsets.append(tuple(noise.uniform(-noise_level, noise_level, size=2)) if noise_level else (0.0, 0.0))
        ctx = RobotContext(entry.zone, entry.program, entry.config, match.mode, costs, program_rng, noise, recorder,
                           numpy_seed=numpy_seed)
        ctx.memory = memory
        ctx.untrusted = match.untrusted
        contexts.append(ctx)
    scheduler = Scheduler(contexts, wall_limit=wall_limit, heartbeat=heartbeat)
    code_cache: dict = {}
    files = DataFiles(match.base_dir, recorder, recorded_files)
    programs = []
    for entry, ctx in zip(match.robots, contexts):
        program = Program(ctx, match.base_dir, source_name(match, entry.program_path), code_cache, files)
        programs.append(program)
        scheduler.start(ctx, program.run)

    vision_scene = vision.build_scene(
        match.arena, arena_geometry.wall_markers(match.arena),
        [(b.length, b.width, b.height) for b in world.bodies if b.kind == BodyKind.ROBOT],
        [b.ident for b in world.bodies if b.kind == BodyKind.TOKEN])
    for index, ctx in enumerate(contexts):
        ctx.camera = _camera(index, ctx, world, vision_scene, writer, memory.engine)

    a = match.arena
    zone_rects = [arena_geometry.zone_rect(a, z) for z in TEAMS]
    token_zone_rects = [arena_geometry.zone_rect(a, z, arena_geometry.WALL_ALLOWANCE) for z in TEAMS]
    robot_sizes = ([r.config.body.length for r in match.robots], [r.config.body.width for r in match.robots])
    n_robots = len(contexts)
    left_zone: set[int] = set()
    total_steps = max(1, round(match.duration * STEPS_PER_SECOND))
    status, abort, t = Status.COMPLETE, None, 0

    sample_scores = _Scorer(world, match.arena.token_size, token_zone_rects, left_zone)

    last_sample = scoring.NOTHING_SCORED

    wheels_set = [[0.0, 0.0] for _ in contexts]   # the motor values each robot's wheels were set from
    writer.poses(0, 0, world.poses())
    # On disk before any program runs: a recording that dies in its first second still leaves a
    # file with its inputs, which can be finished and opened.
    writer.flush()
    wall_start = _wall()
    with patched(), isolation.match_state(), memory:
        try:
            for step in range(1, total_steps + 1):
                if should_stop is not None and should_stop():
                    status = Status.INTERRUPTED
                    break
                t = step * STEP_NS
                scheduler.run_until(t)
                if recorder.pending:
                    recorder.deliver()
                for i, ctx in enumerate(contexts):
                    drive = ctx.drive
                    if drive != wheels_set[i]:
                        wheels_set[i] = list(drive)
                        (off_l, off_r), base = offsets[i], ctx.config.drive.base_speed / 100.0
                        world.set_wheels(i, base * drive[0] * (1 + off_l), base * drive[1] * (1 + off_r))
                world.step()
                poses = world.poses()
                writer.poses(t, step, poses)
                if len(left_zone) < n_robots:
                    _check_left_zone(poses, contexts, robot_sizes, zone_rects, left_zone)
                if step % SCORE_EVERY == 0:
                    sample = sample_scores()
                    writer.score(t, sample.scores)
                    if sample.breakdown != last_sample.breakdown:
                        for change in scoring.changes(t, last_sample, sample):
                            writer.score_change(change)
                    last_sample = sample
                if pace is not None:
                    ahead = wall_start + t / NS / pace - _wall()
                    if ahead > 0:
                        _sleep(ahead)
                if step % STEPS_PER_SECOND == 0:
                    writer.state_hash(t, step // STEPS_PER_SECOND, _state_hash(world, contexts))
                    writer.flush()
                    if on_progress is not None:
                        on_progress(step / STEPS_PER_SECOND, total_steps / STEPS_PER_SECOND)
            else:
                t = total_steps * STEP_NS
        except Backstop as exc:
            status = Status.ABORTED
            abort = Abort(exc.zone, exc.file, exc.line, str(exc))
            writer.event(t, exc.zone, EventKind.ABORTED, file=abort.file, line=abort.line, message=abort.message)
        finally:
            scheduler.stop_all()
            for program in programs:
                program.close()
        for ctx in contexts:
            ctx.flush_output()
        if recorder.pending:
            recorder.deliver()

    scored = sample_scores()
    if scored.breakdown != last_sample.breakdown:  # ended between two samples (interrupted, aborted)
        for change in scoring.changes(t, last_sample, scored):
            writer.score_change(change)
    result = Result(
        status=status,
        recorded_until=t / NS,
        duration=float(match.duration),
        seed=match.seed,
        scores=scored.scores,
        breakdown=tuple(scored.breakdown),
        robots=tuple(RobotOutcome(ctx.zone, ctx.program, ctx.status, ctx.exit_code, ctx.error) for ctx in contexts),
        abort=abort,
    )
    writer.result(t, result)
    return Recording(writer.finish(), result)


def _camera(index, ctx, world, scene, writer, engine):
    """Robot `index`'s camera: capture from the world as it is now, log the see() record (under
    the engine's memory cap: see _Recorder). `library` is how the robot's library reads the
    picture (vision.capture's keywords)."""
    config = ctx.config.camera

    def camera(res, t_ns, **library):
        with engine:
            return capture(res, t_ns, **library)

    def capture(res, t_ns, **library):
        for mode in vision.CAMERA_FOCAL_LENGTHS:
            if mode == res:
                res = mode
                break
        else:
            raise ValueError("Invalid resolution: {}".format(res))
        timestamp = (EPOCH_NS + t_ns) / NS
        shot = vision.capture(scene, world.poses(), world.velocities(), index, config, res, ctx.zone,
                              timestamp, ctx.noise, **library)
        latency_ns = round(vision.capture_latency(config, res) * NS)
        record = shot.record
        writer.see(t_ns, SeeRecord(ctx.zone, t_ns, t_ns + latency_ns, tuple(res), SeeCamera(**record["camera"]),
                                   tuple(record["seen"]), tuple(record["rejected"])))
        return shot.markers, vision.stats_times(config, res), latency_ns

    return camera


def _check_left_zone(poses, contexts, robot_sizes, zone_rects, left_zone):
    """A team earns its point once its robot has been entirely outside its own zone."""
    lengths, widths = robot_sizes
    corners = arena_geometry.box_corners(poses[:len(contexts)], lengths, widths)
    robots = [scoring.RobotState(ctx.zone, corners[i]) for i, ctx in enumerate(contexts) if ctx.zone not in left_zone]
    left_zone.update(scoring.teams_outside(robots, zone_rects))


class _Scorer:
    """The score of the moment (SPEC 2), from the world as it is: call it for a ScoreResult.

    Scoring depends only on the tokens' poses, the robot-token contacts and the teams that have
    left their zones; when none of those changed since the last sample (tokens at rest, often
    half the samples of a match), the last result is the answer and is given again."""

    def __init__(self, world, token_size: float, zone_rects, left_zone: set):
        self.world, self.token_size, self.zone_rects, self.left_zone = world, token_size, zone_rects, left_zone
        self.first = sum(1 for b in world.bodies if b.kind == BodyKind.ROBOT)
        self.tokens = world.bodies[self.first:]
        self._inputs = None
        self._result = None

    def __call__(self) -> scoring.ScoreResult:
        world = self.world
        poses = world.poses()[self.first:]
        bodies = world.bodies
        touching = [(bodies[r].ident, bodies[k].ident) for r, k in world.touching()]
        inputs = (poses.tobytes(), touching, len(self.left_zone))   # left_zone only grows
        if inputs == self._inputs:
            return self._result
        corners = arena_geometry.box_corners(poses, self.token_size, self.token_size)
        tokens = [scoring.TokenState(b.ident, c) for b, c in zip(self.tokens, corners)]
        self._inputs, self._result = inputs, scoring.score(tokens, self.zone_rects, touching, self.left_zone)
        return self._result
