"""The decision channel's spaces, masks and validation."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from learned import play, scripted_policy
from scenes import twin_deadlock

from ost_env import ost_v0
from ost_env.config import OSTConfig
from ost_env.decision_space import KINDS


def first_pending(env, seed=0, policy=scripted_policy):
    """Step with the scripted policy until some robot has a decision pending."""
    env.reset(seed=seed)
    while env.agents and not env.pending():
        env.step(policy(env))
    assert env.pending(), "no decision came"
    return env.pending()


def test_without_learned_modules_the_spaces_are_unchanged():
    env = ost_v0.parallel_env()
    assert env.action_space("robot_0") == spaces.Discrete(1)
    assert isinstance(env.observation_space("robot_0"), spaces.Box)
    obs, _ = env.reset(seed=0)
    assert isinstance(obs["robot_0"], np.ndarray)


def test_learned_cooperation_spaces_and_masks():
    env = ost_v0.parallel_env(learned_modules=("cooperation",), decision_options=4)
    assert env.action_space("robot_0") == spaces.Discrete(1 + 16)
    space = env.observation_space("robot_0")
    assert isinstance(space, spaces.Dict) and set(space.spaces) == {"observation", "action_mask"}
    obs, _ = env.reset(seed=0)
    for a in env.agents:
        assert space.contains(obs[a])
        assert obs[a]["action_mask"].tolist() == [1] + [0] * 16  # nothing pending: no-op only
    pending = first_pending(env)
    (agent, point), *_ = pending.items()
    mask = env.action_mask(agent)
    assert mask[0] == 0, "a pending decision must be answered"
    layout = env.decisions.layout
    obs = env.decisions.observe(
        env.observer.observe(env.world, env.robots, env.search, env.tick, env._seen), env
    )[agent]
    kind = obs["observation"][layout.slices["decision"]]
    assert kind.tolist() == [1.0 if k == point.kind else 0.0 for k in KINDS]
    options = obs["observation"][layout.slices["options"]].reshape(4, -1)
    shown = min(4, len(point.options))
    assert options[:shown, 0].tolist() == [1.0] * shown and not options[shown:].any()
    if point.kind == "offer-help":
        assert np.flatnonzero(mask).tolist() == [1 + i for i in range(shown)] + [5]
    assert (obs["action_mask"] == mask).all()


def test_an_action_outside_the_mask_raises_and_changes_nothing():
    env = ost_v0.parallel_env(learned_modules=("cooperation",))
    pending = first_pending(env)
    agent = next(iter(pending))
    before = (env.tick, env.world.robot_positions.copy(), [a.state for a in env.robots])
    actions = scripted_policy(env)
    closed = int(np.flatnonzero(env.action_mask(agent) == 0)[0])
    for bad in (closed, 17, -1, 1.0, "1", None):
        with pytest.raises((ValueError, TypeError), match=agent):
            env.step({**actions, agent: bad})
    other = next(a for a in env.agents if a != agent)
    with pytest.raises(ValueError, match=f"action of {other} is 3, not open"):
        env.step({**actions, other: 3})
    assert env.pending() == pending
    assert before[0] == env.tick and (before[1] == env.world.robot_positions).all()
    assert before[2] == [a.state for a in env.robots]
    env.step(actions)  # the scripted answer still works afterwards


def test_illegal_action_noop_falls_back_to_the_script():
    config = {"n_robots": 2, "objects": twin_deadlock(), "max_cycles": 3000}
    base = play(ost_v0.parallel_env(**config), 0)
    env = ost_v0.parallel_env(**config, learned_modules=("cooperation",), illegal_action="noop")
    garbage = play(env, 0, lambda e: {a: 16 for a in e.agents})  # never open in any mask here
    assert garbage["decisions"] > 0
    assert garbage["record"]["ticks"] == base["record"]["ticks"]


def test_a_policy_that_declines_changes_the_episode():
    """The freedoms are real: declining every help request leaves the twin deadlock to the
    timeouts, and never accepting partners keeps the requesters waiting until truncation."""
    config = {"n_robots": 2, "objects": twin_deadlock(), "max_cycles": 3000}
    env = ost_v0.parallel_env(**config, learned_modules=("cooperation",), decision_options=2)

    def stubborn(e):
        out = {}
        for a in e.agents:
            point = e.pending().get(a)
            if point is None:
                out[a] = 0
            elif point.kind == "offer-help":
                out[a] = 1 + 2  # decline
            elif point.kind == "select-partner":
                out[a] = 1  # accept none
            else:
                out[a] = e.scripted_action(a)
        return out

    run = play(env, 0, stubborn)
    assert not run["record"]["completed"] and run["record"]["ticks"] == 3000
    assert run["record"]["messages"].get("accept", 0) == 0


def test_motion_spaces_and_velocity_validation():
    env = ost_v0.parallel_env(learned_modules={"motion": [1]})
    assert env.action_space("robot_0") == spaces.Box(-1.0, 1.0, (2,), np.float64)
    first_pending(env, policy=lambda e: {a: np.zeros(2) for a in e.agents})
    assert list(env.pending()) == ["robot_1"]
    point = env.pending()["robot_1"]
    assert point.kind == "velocity" and len(point.scripted) == 2
    actions = {a: np.zeros(2) for a in env.agents}
    for bad in (np.array([np.nan, 0.0]), np.array([1.5, 0.0]), np.zeros(3), "x"):
        with pytest.raises(ValueError, match="velocity of robot_1"):
            env.step({**actions, "robot_1": bad})
    before = env.world.robot_positions.copy()
    env.step({**actions, "robot_1": np.array([1.0, 0.0])})
    moved = env.world.robot_positions - before
    assert moved[1, 0] > 0.05 and abs(moved[1, 1]) < 0.05  # it went where it was told


def test_learned_search_chooses_among_the_uncovered_own_cells():
    env = ost_v0.parallel_env(learned_modules={"search": [2]})
    env.reset(seed=0)
    cells = env.search.cells_per_robot
    assert env.action_space("robot_0") == spaces.Discrete(1 + cells)
    layout = env.decisions.layout
    assert layout.slices["coverage"].stop - layout.slices["coverage"].start == cells
    first_pending(env)
    assert list(env.pending()) == ["robot_2"]
    point = env.pending()["robot_2"]
    covered = env.search.covered_of(2)
    assert [p.index for p in point.options] == np.flatnonzero(~covered).tolist()
    mask = env.action_mask("robot_2")
    assert np.flatnonzero(mask).tolist() == [1 + k for k in np.flatnonzero(~covered)]
    # send it to the far corner cell of its subarea, against the sweep's order
    far = point.options[-1]
    actions = {a: 0 for a in env.agents}
    env.step({**actions, "robot_2": 1 + far.index})
    assert env.search.target(2) == far.index
    assert tuple(env.search.goal[2]) == far.location
    if covered.any():
        closed = 1 + int(np.flatnonzero(covered)[0])
        with pytest.raises(ValueError, match="not open"):
            env.step({**actions, "robot_2": closed})


def test_motion_and_cooperation_together_take_a_dict_action():
    env = ost_v0.parallel_env(learned_modules=("motion", "cooperation"))
    space = env.action_space("robot_0")
    assert isinstance(space, spaces.Dict) and set(space.spaces) == {"decision", "velocity"}
    env.reset(seed=0)
    with pytest.raises(ValueError, match="keys 'decision' and 'velocity'"):
        env.step({a: 0 for a in env.agents})
    env.step(scripted_policy(env))


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"learned_modules": ("vision",)}, "unknown module 'vision'"),
        ({"learned_modules": {"cooperation": [4]}}, r"robot 4 out of range; robots are 0\.\.3"),
        ({"learned_modules": "cooperation"}, "sequence of module names or a mapping"),
        ({"learned_modules": ("cooperation",), "decision_options": 1}, "at least n_max - 1 = 2"),
        ({"decision_options": 9}, r"decision_options must be an int in 1\.\.8"),
        ({"step_mode": "tock"}, "step_mode must be one of"),
        ({"illegal_action": "ignore"}, "illegal_action must be one of"),
        (
            {"learned_modules": ("cooperation",), "script": "docs/examples/polite.ost"},
            None,
        ),
    ],
)
def test_bad_learned_configs_are_clear_errors(kwargs, message):
    if message is None:
        ost_v0.parallel_env(**kwargs)  # a user script with decisions is fine
        return
    with pytest.raises(ValueError, match=message):
        ost_v0.parallel_env(**kwargs)


def test_learned_modules_are_in_the_digest_the_record_and_survive_reset():
    plain, learned = OSTConfig(), OSTConfig(learned_modules={"cooperation": [2, 0]})
    assert plain.digest() != learned.digest()
    assert learned.to_dict()["learned_modules"] == {"cooperation": [0, 2]}
    env = ost_v0.parallel_env(learned_modules={"cooperation": [2, 0]})
    for seed in (0, 1):
        env.reset(seed=seed)
        assert env.manager.binding(0, "cooperation") == "learned"
        assert env.manager.binding(1, "cooperation") == "scripted"
    assert env.episode_record()["config_digest"] == learned.digest()
