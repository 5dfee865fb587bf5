"""Each robot's observation row against a reference built from the env's public state: the
world's bodies, each robot's FSA, and sensing done by brute force over every object (not the
env's sensing query), every tick of several episodes, including N = 8 with many help
requests deferred."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ost_env import ost_v0
from ost_env.observation import SENSED_SLOTS
from ost_env.world.physics import DELIVERED


def _expected(env) -> np.ndarray:  # type: ignore[no-untyped-def]
    cfg, world = env.config, env.world
    p = world.params
    w, h, speed, sense = p.area_width, p.area_height, p.speed, p.sensing_radius
    n_max = max(cfg.largest_n or cfg.n_max, 1)
    wait = max(cfg.wait_timeout_ticks, 1)
    s = env.layout.slices
    progress = env.search.progress()
    rows = np.zeros((cfg.n_robots, env.layout.size))
    for r, agent in enumerate(env.robots):
        row = rows[r]
        x, y = (float(v) for v in world.robot_positions[r])
        vx, vy = (float(v) for v in world.robot_velocities[r])
        row[s["position"]] = (x / w, y / h)
        row[s["velocity"]] = (vx / speed, vy / speed)
        row[s["state"].start + list(env.states).index(agent.state)] = 1.0
        row[s["time_in_state"]] = (env.tick - agent.entered_tick) / wait
        near = []
        for k in range(world.n_objects):
            ox, oy = (float(v) for v in world.object_positions[k])
            reach = sense + float(world.object_radii[k])
            d2 = (x - ox) ** 2 + (y - oy) ** 2
            if world.object_status[k] != DELIVERED and d2 <= reach * reach:
                near.append(((ox - x) ** 2 + (oy - y) ** 2, k, ox - x, oy - y))
        for slot, (_, k, dx, dy) in enumerate(sorted(near)[:SENSED_SLOTS]):
            base = s["sensed"].start + 4 * slot
            row[base : base + 4] = (1.0, dx / sense, dy / sense, int(world.object_n[k]) / n_max)
        job = agent.memory.job
        if job is not None:
            row[s["job"]] = (1.0, (job.location[0] - x) / w, (job.location[1] - y) / h,
                             job.n_required / n_max)  # fmt: skip
        row[s["partners"]] = len(agent.memory.partners) / max(1, n_max - 1)
        helps = [m.job.location for m in agent.deferred if m.kind == "help" and m.job]
        replies = sum(m.kind == "reply" for m in agent.deferred)
        row[s["replies"]] = replies / cfg.n_robots
        if helps:
            d = [(hx - x) ** 2 + (hy - y) ** 2 for hx, hy in helps]
            hx, hy = helps[d.index(min(d))]
            row[s["help_requests"]] = (len(helps) / cfg.n_robots, (hx - x) / w, (hy - y) / h)
        row[s["holding"]] = 1.0 if world.robot_holding[r] >= 0 else 0.0
        row[s["subarea_progress"]] = progress[r]
    return np.clip(rows, env.layout.low, env.layout.high).astype(np.float32)


N8 = {"n_robots": 8, "n_objects": 16, "area_width": 28.0, "area_height": 28.0}


@pytest.mark.parametrize(("config", "seed", "ticks"), [({}, 0, 1500), ({}, 7, 800), (N8, 1, 900)])
def test_every_row_matches_the_reference_on_every_tick(config, seed, ticks) -> None:  # type: ignore[no-untyped-def]
    env = ost_v0.parallel_env(**config)
    obs, _ = env.reset(seed=seed)
    seen = {"sensed": 0, "job": 0, "partners": 0, "help_requests": 0, "holding": 0}
    for _ in range(ticks):
        want = _expected(env)
        got = np.stack([obs[a] for a in env.possible_agents])
        # The reference rounds once from float64 like the env; the tolerance is float32's.
        np.testing.assert_allclose(got, want, rtol=0, atol=2e-7)
        for name in seen:
            seen[name] += int((want[:, env.layout.slices[name]] != 0).any(axis=1).sum())
        if not env.agents:
            break
        obs, *_ = env.step({a: 0 for a in env.agents})
    assert all(seen.values()), seen  # every kind of entry was exercised
    assert math.isfinite(float(got.sum()))
