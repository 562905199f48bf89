"""Capture cost of the camera model in the standard arena (not a test).

Builds the built-in Gold Rush arena (21 tokens) with four default robots at their zone starts
(0.25 m into the arena from the centre of their wall, facing the centre) and times
`robocon.engine.vision.capture` from every zone at 640 x 480 and 1920 x 1440, with the default
2019 camera (corner noise and libkoki's pose estimate for every marker seen). A trivial baseline
(one small numpy operation and one random draw, the least any capture does) is timed in the same
run so the numbers can be compared across machines.

    python benchmarks/bench_vision.py [--calls N]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from robocon.engine.arena import start_pose, wall_markers
from robocon.engine.config import Start, load_arena, load_robot_config
from robocon.engine.vision import build_scene, capture


def _stats(samples: list[float]) -> tuple[float, float]:
    samples = sorted(samples)
    return samples[len(samples) // 2], samples[min(len(samples) - 1, int(len(samples) * 0.95))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000, help="captures per resolution")
    args = parser.parse_args()

    arena = load_arena(None)
    robot = load_robot_config(None)
    body = robot.body
    robots = [start_pose(arena, zone, Start(0.25, 0.0, 0.0)) for zone in range(4)]
    tokens = [(t.x, t.y, math.radians(t.heading)) for t in arena.tokens]
    poses = np.array(robots + tokens, dtype=float)
    velocities = np.zeros_like(poses)
    scene = build_scene(arena, wall_markers(arena), [(body.length, body.width, body.height)] * 4,
                        [t.code for t in arena.tokens])
    rng = np.random.default_rng(0)
    print(f"standard arena: {len(tokens)} tokens, 4 robots, camera {robot.camera}")

    base = []
    for _ in range(args.calls):
        t0 = time.perf_counter()
        _ = poses * 2.0
        rng.uniform(-1.0, 1.0, size=len(poses))
        base.append(time.perf_counter() - t0)
    base_med, _ = _stats(base)
    print(f"baseline (one numpy op + one draw): median {base_med * 1e6:.1f} us")

    for res in ((640, 480), (1920, 1440)):
        samples = []
        seen = rejected = 0
        for i in range(args.calls):
            zone = i % 4
            t0 = time.perf_counter()
            cap = capture(scene, poses, velocities, zone, robot.camera, res, zone, 0.0, rng)
            samples.append(time.perf_counter() - t0)
            seen += len(cap.markers)
            rejected += len(cap.record["rejected"])
        med, p95 = _stats(samples)
        print(
            f"{res[0]}x{res[1]}: median {med * 1e3:.3f} ms, p95 {p95 * 1e3:.3f} ms "
            f"({med / base_med:.0f}x baseline); per capture {seen / args.calls:.1f} seen, "
            f"{rejected / args.calls:.1f} rejected"
        )


if __name__ == "__main__":
    main()
