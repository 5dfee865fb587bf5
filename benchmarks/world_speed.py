"""Micro-benchmark of the physical layer: microseconds per tick, by team size.

Run ``python -m benchmarks.world_speed``. For N robots and M = N objects it times, per tick,
``World.step`` (free robots driven by one fixed set of navigate's commands, so many end up
pressed against walls and objects; no carrying), the ``navigate`` call alone (robots and objects
as obstacles), ``objects_within`` alone, and bare pymunk (the same bodies, no walls, 4 substeps,
velocities set body by body) for comparison. Figures move 30-40 % with machine load; compare rows of
one run only.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
import pymunk

from ost_env.capabilities import navigate, objects_within
from ost_env.world import PhysicsParams, World, generate_objects, partition, robot_starts


def _per_call_us(fn: Callable[[], object], repeat: int) -> float:
    fn()
    best = math.inf
    for _ in range(3):
        t = time.perf_counter()
        for _ in range(repeat):
            fn()
        best = min(best, (time.perf_counter() - t) / repeat)
    return best * 1e6


def _scene(n: int) -> tuple[PhysicsParams, World]:
    side = 20.0 * math.sqrt(n / 8)  # keep the density of the default 8-robot task
    p = PhysicsParams(area_width=side, area_height=side)
    starts = robot_starts(p, partition(n, side, side))
    objs = generate_objects(np.random.default_rng(0), n, 3, p, starts)
    return p, World(p, starts, objs)


def _bare_pymunk(p: PhysicsParams, w: World) -> Callable[[], None]:
    space = pymunk.Space()
    bodies = []
    for x, y in w.robot_positions:
        b = pymunk.Body(1.0, math.inf)
        b.position = (float(x), float(y))
        space.add(b, pymunk.Circle(b, p.robot_radius))
        bodies.append(b)
    for (x, y), r in zip(w.object_positions, w.object_radii, strict=True):
        k = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        k.position = (float(x), float(y))
        space.add(k, pymunk.Circle(k, float(r)))
    rng = np.random.default_rng(1)
    vel = [tuple(v) for v in rng.uniform(-0.05, 0.05, size=(len(bodies), 2)).tolist()]

    def tick() -> None:
        for b, v in zip(bodies, vel, strict=True):
            b.velocity = v
        for _ in range(p.substeps):
            space.step(p.substep_dt)

    return tick


def _row(n: int) -> str:
    p, w = _scene(n)
    goals = np.random.default_rng(2).uniform(1.0, p.area_width - 1.0, size=(n, 2))
    active = np.ones(n, dtype=bool)
    mask = np.ones(n, dtype=bool)

    def nav() -> np.ndarray:
        return navigate(w.robot_positions, goals, active, p,
                        object_positions=w.object_positions, object_radii=w.object_radii,
                        object_mask=mask)  # fmt: skip

    def sense() -> object:
        return objects_within(w.robot_positions, w.object_positions, w.object_radii,
                              p.sensing_radius, mask)  # fmt: skip

    v = nav()
    reps = max(200, 20000 // n)
    step_us = _per_call_us(lambda: w.step(v), reps)
    nav_us = _per_call_us(nav, reps)
    sense_us = _per_call_us(sense, reps)
    bare_us = _per_call_us(_bare_pymunk(p, w), reps)
    total = step_us + nav_us + sense_us
    return (f"{n:>5} {step_us:>9.1f}us {nav_us:>7.1f}us {sense_us:>6.1f}us {total:>6.1f}us "
            f"{bare_us:>6.1f}us")  # fmt: skip


def main() -> None:
    print(f"{'N=M':>5} {'World.step':>11} {'navigate':>9} {'sensing':>8} {'sum':>8} {'pymunk':>8}")
    for n in (8, 32, 128, 256):
        print(_row(n))


if __name__ == "__main__":
    main()
