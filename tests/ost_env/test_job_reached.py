"""The world fact behind the guard ``not-waiting-at-job``: a committed robot has reached its
job's object once it has been within grasp of it (or held it) at the start of some tick since
it committed, and stays so while it keeps that commitment, pushed off or not. Checked on every
tick of whole episodes against the robots' positions, computed here from the geometry."""

from __future__ import annotations

import numpy as np
import pytest
from scenes import two_incomplete_groups

from ost_env import ost_v0
from ost_env.modules.behaviour import COMMITTED, behaviours_of


def _commitments(env, behaviour):
    out = []
    for agent in env.robots:
        job = agent.memory.job
        out.append(job.object_id if job is not None and behaviour[agent.state] in COMMITTED else -1)
    return out


def _at(world, robot, obj):
    if int(world.robot_holding[robot]) == obj:
        return True
    if int(world.robot_holding[robot]) >= 0 or int(world.object_status[obj]) == 2:  # DELIVERED
        return False
    centre = world.object_positions[obj]
    gap = float(np.hypot(*(world.robot_positions[robot] - centre)))
    gap -= world.params.robot_radius + float(world.object_radii[obj])
    return gap <= world.params.grasp_margin


def _drive_off(world, robot, obj):
    """Drive ``robot`` straight away from object ``obj`` at top speed for 20 world steps."""
    away = world.robot_positions[robot] - world.object_positions[obj]
    velocity = np.zeros((len(world.robot_positions), 2))
    velocity[robot] = world.params.speed * away / np.linalg.norm(away)
    for _ in range(20):
        world.step(velocity)


@pytest.mark.parametrize(
    ("config", "seed"),
    [
        ({"n_robots": 3, "objects": two_incomplete_groups(), "max_cycles": 4000}, 0),
        ({"n_robots": 4, "n_objects": 6, "n_max": 3}, 1),
        ({"n_robots": 4, "n_objects": 6, "n_max": 3}, 2),
    ],
)
def test_a_robot_has_reached_its_job_from_the_tick_it_is_there_until_it_leaves_the_job(
    config, seed
):
    env = ost_v0.parallel_env(**config)
    env.reset(seed=seed)
    world, motion = env.world, env.motion
    behaviour = behaviours_of(env.script)
    n = env.config.n_robots
    reached = [-1] * n  # the oracle: the object each robot has been at since committing to it
    pushed_off = waiting = 0
    while env.agents:
        # the tick's start: what the modules see before physics moves anyone
        committed = _commitments(env, behaviour)
        for r in range(n):
            obj = committed[r]
            if obj < 0:
                reached[r] = -1
            elif reached[r] != obj:
                reached[r] = obj if _at(world, r, obj) else -1
        env.step({a: 0 for a in env.agents})
        now = _commitments(env, behaviour)
        for r in range(n):
            obj = now[r]
            expected = obj >= 0 and (reached[r] == obj or _at(world, r, obj))
            assert motion.job_reached(r) == expected, (env.tick, r, obj, reached[r])
            if expected and not _at(world, r, obj):
                pushed_off += 1
            waiting += motion.waiting_at_job(r)
    assert waiting > 0  # helpers did stand at incomplete groups
    assert pushed_off == 0  # these episodes never push a robot off its object (measured)


def test_a_robot_pushed_off_its_object_has_still_reached_it():
    """The stickiness the episodes above do not exercise: a robot standing at its incomplete
    group is driven away by the physics, and still waits at its job; once it gives the job up
    it has reached nothing."""
    env = ost_v0.parallel_env(n_robots=3, objects=two_incomplete_groups(), max_cycles=4000)
    env.reset(seed=0)
    world, motion = env.world, env.motion
    behaviour = behaviours_of(env.script)
    while not any(motion.waiting_at_job(r) for r in range(3)):
        env.step({a: 0 for a in env.agents})
    env.step({a: 0 for a in env.agents})  # a tick starts with it there
    helper = next(r for r in range(3) if motion.waiting_at_job(r))
    obj = env.robots[helper].memory.job.object_id
    assert _at(world, helper, obj)
    _drive_off(world, helper, obj)
    motion.new_tick(env.robots, behaviour)
    assert not _at(world, helper, obj)  # the geometry says it is off the object now
    assert motion.job_reached(helper) and motion.waiting_at_job(helper)
    env.robots[helper].memory.job = None  # it gives the job up
    motion.new_tick(env.robots, behaviour)
    assert not motion.job_reached(helper) and not motion.waiting_at_job(helper)


def test_a_member_pushed_off_a_group_that_has_reached_its_size_leaves_it_complete(monkeypatch):
    """The guard not-waiting-at-job counts the members that have reached the object (as the
    verifier's model counts arrived ones), not those standing there now: carrying needs them
    there (group_ready), answering isblocked does not."""
    env = ost_v0.parallel_env(n_robots=3, objects=two_incomplete_groups(), max_cycles=4000)
    env.reset(seed=0)
    world, motion = env.world, env.motion
    behaviour = behaviours_of(env.script)

    def reached(obj: int) -> list[int]:
        mine = _commitments(env, behaviour)
        return [r for r in range(3) if mine[r] == obj and motion.job_reached(r)]

    while not any(len(reached(o)) == 2 for o in range(2)):  # a helper has joined an owner
        env.step({a: 0 for a in env.agents})
    obj = next(o for o in range(2) if len(reached(o)) == 2)
    members = reached(obj)
    helper = next(r for r in members if env.robots[r].state.name == "HELPING")
    assert all(motion.waiting_at_job(r) for r in members)  # two of the n = 3 there
    smaller = world.object_n.copy()
    smaller[obj] = 2  # the two there now make the group
    monkeypatch.setattr(world, "_ro_obj_n", smaller)
    motion.new_tick(env.robots, behaviour)
    assert motion.group_ready(obj, env.robots, behaviour)
    assert not any(motion.waiting_at_job(r) for r in members)
    _drive_off(world, helper, obj)
    motion.new_tick(env.robots, behaviour)
    assert not _at(world, helper, obj)
    assert not motion.group_ready(obj, env.robots, behaviour)  # it cannot be carried now
    assert not any(motion.waiting_at_job(r) for r in members)  # but the group has come
