"""The behaviour ``to-resume``: a robot is at its resume point (C-at-resume-point) once it stands
there and no other robot is committed to a job it owns, one it left (H18) whose reject has not
reached that robot yet; the object's delivery ends the wait too. (The untimed model's deadlock
without it: ``docs/verify/hcp-untimed-deadlock-N3-sweep.md``.) Checked on the env's own
condition table, the robots' states and the world set by hand."""

from __future__ import annotations

import numpy as np
import pytest

from ost_env import ost_v0
from ost_env.world import DELIVERED
from protocols.messages import Job
from protocols.model import Event, EventKind, State

AT_RESUME = Event(EventKind.CONDITION, "at-resume-point")


@pytest.fixture
def env():
    env = ost_v0.parallel_env(n_robots=3, n_objects=2, n_max=2, max_cycles=100)
    env.reset(seed=3)
    yield env
    env.close()


def _left_job(env, owner: int, helper: int, state: str = "HELPING") -> Job:
    """``owner`` RETURNING at its resume point, ``helper`` committed to a job ``owner`` owns."""
    base = env.unwrapped
    agents = base.robots
    agents[owner].enter(State("RETURNING"), base.tick)
    agents[owner].memory.job = None
    base.search.resume[owner] = np.array(base.world.robot_positions[owner])
    x, y = base.world.object_positions[0].tolist()
    job = Job(0, (x, y), 2, owner, 0)
    agents[helper].enter(State(state), base.tick)
    agents[helper].memory.job = job
    return job


@pytest.mark.parametrize("state", ["HELPING", "CARRYING"])
def test_a_robot_waits_at_its_resume_point_while_its_old_helper_holds_its_job(env, state):
    base = env.unwrapped
    holds = base._conditions[AT_RESUME]
    _left_job(env, owner=1, helper=2, state=state)
    assert not holds(1, base.robots[1])
    # the helper lets go (X11, X12, X22, X23 clear its job): the robot is there
    base.robots[2].memory.job = None
    assert holds(1, base.robots[1])


def test_only_a_committed_helper_of_its_own_job_holds_it(env):
    base = env.unwrapped
    holds = base._conditions[AT_RESUME]
    job = _left_job(env, owner=1, helper=2)
    # a job of another owner does not hold robot 1
    base.robots[2].memory.job = Job(job.object_id, job.location, 2, 0, 0)
    assert holds(1, base.robots[1])
    # robot 1's job, but robot 2 no longer committed to it (standing, awaiting an answer)
    base.robots[2].memory.job = job
    base.robots[2].enter(State("S-REPLY"), base.tick)
    assert holds(1, base.robots[1])
    # nor a delivered object
    base.robots[2].enter(State("HELPING"), base.tick)
    assert not holds(1, base.robots[1])
    status = base.world.object_status  # a read-only view of the world's own array
    status.base[0] = DELIVERED
    assert status[0] == DELIVERED
    assert holds(1, base.robots[1])


def test_away_from_its_resume_point_it_is_not_there(env):
    base = env.unwrapped
    holds = base._conditions[AT_RESUME]
    _left_job(env, owner=1, helper=2)
    base.robots[2].memory.job = None
    base.search.resume[1] = base.world.robot_positions[1] + np.array([3.0, 0.0])
    assert not holds(1, base.robots[1])
