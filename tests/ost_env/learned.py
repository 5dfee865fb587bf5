"""Helpers for the learned-module tests: policies and trajectory records."""

from __future__ import annotations

from typing import Any

import numpy as np


def scripted_policy(env: Any) -> dict[str, Any]:
    return {a: env.scripted_action(a) for a in env.agents}


def random_policy(rng: np.random.Generator):
    def act(env: Any) -> dict[str, Any]:
        out: dict[str, Any] = {}
        space = env.action_space(env.possible_agents[0])
        for a in env.agents:
            mask = env.action_mask(a)
            choice = int(rng.choice(np.flatnonzero(mask)))
            velocity = rng.uniform(-1.0, 1.0, 2)
            if space.__class__.__name__ == "Dict":
                out[a] = {"decision": choice, "velocity": velocity}
            elif space.__class__.__name__ == "Box":
                out[a] = velocity
            else:
                out[a] = choice
        return out

    return act


def play(env: Any, seed: int, policy=None, on_tick=None) -> dict[str, Any]:
    """One episode; ``positions[tick]`` holds the robots' and objects' positions at the end of
    every tick a step ended on (every tick in tick mode). Returns the record, the positions,
    the steps taken and the decisions answered."""
    env.reset(seed=seed)
    positions: dict[int, bytes] = {}
    steps = decisions = batches = 0
    infos: dict[str, Any] = {}
    while env.agents:
        actions = policy(env) if policy is not None else {a: 0 for a in env.agents}
        decisions += len(env.pending())
        batches += bool(env.pending())
        _, _, _, _, infos = env.step(actions)
        steps += 1
        ticks = next(iter(infos.values()))["ticks"]
        if ticks:
            world = env.world
            # a step paused before the tick's physics shows the world as the last completed
            # tick left it; a pause in the release after the last delivery comes after them
            after_physics = not env.pending() or env.delivered == env.world.n_objects
            done = env.tick if after_physics else env.tick - 1
            positions[done] = world.robot_positions.tobytes() + world.object_positions.tobytes()
            if on_tick is not None:
                on_tick(env)
    record = env.episode_record()
    return {
        "record": record,
        "positions": positions,
        "steps": steps,
        "decisions": decisions,
        "batches": batches,
    }
