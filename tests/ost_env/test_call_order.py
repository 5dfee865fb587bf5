"""Call order: reset arguments, close, and the AEC form's per-agent checks.

Regression tests for issue 8 item 7 and issue 9's reset papercuts, then two Hypothesis state
machines, one over the parallel env (reset / step / bad input / render / close) and one over the
AEC form (reset / agent steps / bad actions / close). Each drives a twin that receives only the
calls that were accepted: after every rule the two must agree bit for bit, so a rejected call
that changed anything shows up, and the world's invariants (finite, inside the area, tick
counted) are checked each time. A ``copy.deepcopy`` rule copies the env at any point and goes
on with the copy or the original, which must both stay the twin's equal.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    RuleBasedStateMachine,
    initialize,
    invariant,
    precondition,
    rule,
    run_state_machine_as_test,
)
from pettingzoo.utils.conversions import parallel_to_aec_wrapper

from ost_env import ost_v0

CONFIG: dict[str, Any] = {"n_robots": 2, "n_max": 2, "n_objects": 2, "max_cycles": 40}
BAD_SEEDS = [True, False, np.bool_(True), -1, np.int64(-5), 1.5, np.float64(2.0), "3", [1]]
BAD_ACTIONS: list[Any] = [1, -1, 0.5, 0.0, None, "a", True, np.array([0]), np.nan, 2**70]
NOOP = {"robot_0": 0, "robot_1": 0}
MACHINE_CONFIG = {**CONFIG, "max_cycles": 8}  # short episodes, so that machines reach the end


def world_state(env: Any) -> tuple[Any, ...]:
    """Everything a rejected call must leave as it was (parallel env)."""
    if not env._reset_done:
        return (env._reset_done, env.closed)
    return (
        env.tick,
        env.world.robot_positions.tobytes(),
        env.world.object_positions.tobytes(),
        tuple(r.state for r in env.robots),
        env.channel.in_flight,
        len(env.manager.engine.firings),
        tuple(env.agents),
        env.closed,
        env.seed_used,
    )


def check_world(env: Any) -> None:
    if not env._reset_done:
        return
    world = env.world
    assert np.isfinite(world.robot_positions).all() and np.isfinite(world.object_positions).all()
    assert world.all_inside()


# -- reset arguments ------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", BAD_SEEDS, ids=repr)
def test_bad_seeds_are_rejected_in_the_envs_words(seed: Any) -> None:
    """reset(seed=True) was accepted (as seed 1); reset(seed=-1) gave numpy's "expected
    non-negative integer"."""
    env = ost_v0.parallel_env(**CONFIG)
    env.reset(seed=0)
    env.step(dict(NOOP))
    before = world_state(env)
    with pytest.raises(ValueError, match=r"reset\(seed=\.\.\.\) must be None or an int >= 0"):
        env.reset(seed=seed)
    assert world_state(env) == before
    aec = ost_v0.env(**CONFIG)
    with pytest.raises(ValueError, match="seed"):
        aec.reset(seed=seed)


def test_numpy_seed_gives_the_int_seed_trajectory() -> None:
    a, b = ost_v0.parallel_env(**CONFIG), ost_v0.parallel_env(**CONFIG)
    a.reset(seed=np.int64(7))
    b.reset(seed=7)
    assert a.seed_used == 7 and type(a.seed_used) is int
    for _ in range(30):
        oa, *_ = a.step(dict(NOOP))
        ob, *_ = b.step(dict(NOOP))
        assert all(oa[k].tobytes() == ob[k].tobytes() for k in oa)


def test_options_are_accepted_and_ignored() -> None:
    """PettingZoo's api_test passes {"options": 1}; options must be a mapping."""
    a, b = ost_v0.parallel_env(**CONFIG), ost_v0.parallel_env(**CONFIG)
    oa, _ = a.reset(seed=3, options={"options": 1, "anything": [2]})
    ob, _ = b.reset(seed=3)
    assert all(oa[k].tobytes() == ob[k].tobytes() for k in oa)
    before = world_state(a)
    for bad in (3, "x", [("a", 1)]):
        with pytest.raises(TypeError, match="options"):
            a.reset(seed=0, options=bad)
        assert world_state(a) == before


# -- close -----------------------------------------------------------------------------------------
def test_step_and_render_after_close_raise_until_reset() -> None:
    """step() used to go on working after close()."""
    env = ost_v0.parallel_env(**CONFIG, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(dict(NOOP))
    env.render()
    env.close()
    before = world_state(env)
    with pytest.raises(RuntimeError, match="closed"):
        env.step(dict(NOOP))
    with pytest.raises(RuntimeError, match="closed"):
        env.render()
    assert world_state(env) == before
    json_ready = env.episode_record()  # results stay readable after close
    assert json_ready["ticks"] == 1
    env.reset(seed=0)  # reopens
    fresh = ost_v0.parallel_env(**CONFIG)
    fresh.reset(seed=0)
    for _ in range(5):
        obs, *_ = env.step(dict(NOOP))
        ref, *_ = fresh.step(dict(NOOP))
        assert all(obs[k].tobytes() == ref[k].tobytes() for k in obs)
    assert env.render().shape[2] == 3


# -- the AEC form ----------------------------------------------------------------------------------
@pytest.mark.parametrize("make", [ost_v0.env, ost_v0.raw_env], ids=["env", "raw_env"])
@pytest.mark.parametrize("action", BAD_ACTIONS, ids=repr)
@pytest.mark.parametrize("position", [0, 1], ids=["first-agent", "last-agent"])
def test_aec_rejects_an_illegal_action_at_its_own_step(
    make: Any, action: Any, position: int
) -> None:
    """The first agent's invalid action used to be buffered silently, and every later step
    failed on it until reset(); now it raises at that agent's own step and nothing is kept."""
    env, twin = make(**CONFIG), make(**CONFIG)
    for e in (env, twin):
        e.reset(seed=0)
        for _ in range(position):
            e.step(0)
    agent = f"robot_{position}"
    assert env.agent_selection == agent
    with pytest.raises(ValueError, match=agent):
        env.step(action)
    assert env.agent_selection == agent and env.unwrapped.tick == 0
    inner = env if isinstance(env, parallel_to_aec_wrapper) else env.env
    assert inner._actions == dict.fromkeys(["robot_0", "robot_1"], 0 if position else None) | {
        agent: None
    }  # the rejected action is not buffered
    for _ in range(8 - position):
        env.step(0)
        twin.step(0)
    assert env.agent_selection == twin.agent_selection and env.unwrapped.tick == 4
    for name in env.agents:
        assert env.observe(name).tobytes() == twin.observe(name).tobytes()
        assert env.last()[1:4] == twin.last()[1:4]


@pytest.mark.parametrize("make", [ost_v0.env, ost_v0.raw_env], ids=["env", "raw_env"])
def test_aec_after_the_end(make: Any) -> None:
    """After the end a step only warned (env) or raised KeyError (raw_env)."""
    env = make(**{**CONFIG, "max_cycles": 3})
    env.reset(seed=0)
    for agent in env.agent_iter():
        done = env.terminations[agent] or env.truncations[agent]
        if done:
            with pytest.raises(ValueError, match="takes None"):
                env.step(0)  # a done agent's step must be None (was an assert)
        env.step(None if done else 0)
    assert env.agents == []
    for action in (0, None):
        with pytest.raises(RuntimeError, match="ended"):
            env.step(action)
    env.reset(seed=0)
    env.step(0)


@pytest.mark.parametrize("make", [ost_v0.env, ost_v0.raw_env], ids=["env", "raw_env"])
def test_aec_step_before_reset_and_after_close(make: Any) -> None:
    env = make(**CONFIG)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(seed=0)
    env.close()
    with pytest.raises(RuntimeError, match="closed"):
        env.step(0)
    env.reset(seed=0)
    env.step(0)
    assert env.agent_selection == "robot_1"


# -- state machines --------------------------------------------------------------------------------
class ParallelCalls(RuleBasedStateMachine):
    """Any order of calls on the parallel env; the twin gets only the accepted ones."""

    @initialize(start=st.integers(0, 3))
    def build(self, start: int) -> None:
        self.env = ost_v0.parallel_env(**MACHINE_CONFIG, render_mode="rgb_array")
        self.twin = ost_v0.parallel_env(**MACHINE_CONFIG)
        self.tick = 0
        self.closed = False
        self.has_reset = False
        if start:  # most runs start reset; the others try everything before reset()
            self.reset(seed=start, options=None)

    def can_step(self) -> bool:
        return self.has_reset and not self.closed and bool(self.twin.agents)

    @rule(seed=st.none() | st.integers(0, 3), options=st.sampled_from([None, {}, {"options": 1}]))
    def reset(self, seed: int | None, options: dict[str, int] | None) -> None:
        seed = 0 if seed is None else seed  # None would draw fresh entropy: no twin to compare
        obs, infos = self.env.reset(seed=seed, options=options)
        ref, ref_infos = self.twin.reset(seed=seed)
        assert all(obs[a].tobytes() == ref[a].tobytes() for a in ref) and infos == ref_infos
        self.tick, self.closed, self.has_reset = 0, False, True

    @rule(seed=st.sampled_from(BAD_SEEDS), options=st.sampled_from([None, 3]))
    def bad_reset(self, seed: Any, options: Any) -> None:
        before = world_state(self.env)
        with pytest.raises((ValueError, TypeError)):
            self.env.reset(seed=seed, options=options)
        assert world_state(self.env) == before

    @rule(ticks=st.integers(1, 8))
    def step(self, ticks: int) -> None:
        for _ in range(ticks):
            if not self.can_step():
                before = world_state(self.env)
                with pytest.raises(RuntimeError):
                    self.env.step(dict(NOOP))
                assert world_state(self.env) == before
                return
            got = self.env.step(dict(NOOP))
            ref = self.twin.step(dict(NOOP))
            self.tick += 1
            assert all(got[0][a].tobytes() == ref[0][a].tobytes() for a in ref[0])
            assert got[1:4] == ref[1:4]

    @rule(agent=st.sampled_from(["robot_0", "robot_1"]), action=st.sampled_from(BAD_ACTIONS))
    def bad_step(self, agent: str, action: Any) -> None:
        before = world_state(self.env)
        with pytest.raises((ValueError, TypeError, RuntimeError)):
            self.env.step({**NOOP, agent: action})
        assert world_state(self.env) == before

    @rule()
    def render(self) -> None:
        before = world_state(self.env)
        if not self.has_reset or self.closed:
            with pytest.raises(RuntimeError):
                self.env.render()
        else:
            frame = self.env.render()
            assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
        assert world_state(self.env) == before

    @rule()
    def close(self) -> None:
        self.env.close()
        self.twin.close()
        self.closed = True

    @rule(go_on_with_the_copy=st.booleans())
    def deepcopy(self, go_on_with_the_copy: bool) -> None:
        copied = copy.deepcopy(self.env)
        assert world_state(copied) == world_state(self.env)
        if go_on_with_the_copy:
            self.env.close()
            self.env = copied
        else:
            copied.close()

    @invariant()
    def agrees_with_the_twin(self) -> None:
        env = getattr(self, "env", None)
        if env is None:
            return
        check_world(env)
        if self.has_reset:
            assert env.tick == self.tick == self.twin.tick
            assert world_state(env) == world_state(self.twin)

    def teardown(self) -> None:
        if hasattr(self, "env"):
            self.env.close()


class AECCalls(RuleBasedStateMachine):
    """Any order of calls on the AEC form (with its order-enforcing wrapper)."""

    @initialize(start=st.integers(0, 3))
    def build(self, start: int) -> None:
        self.env = ost_v0.env(**MACHINE_CONFIG)
        self.twin = ost_v0.env(**MACHINE_CONFIG)
        self.has_reset = False
        self.closed = False
        if start:
            self.reset(seed=start)

    @rule(seed=st.integers(0, 3))
    def reset(self, seed: int) -> None:
        self.env.reset(seed=seed)
        self.twin.reset(seed=seed)
        self.has_reset, self.closed = True, False

    @rule(seed=st.sampled_from(BAD_SEEDS))
    def bad_reset(self, seed: Any) -> None:
        before = self.snapshot()
        with pytest.raises(ValueError):
            self.env.reset(seed=seed)
        assert self.snapshot() == before

    @rule(moves=st.integers(1, 20))
    def step(self, moves: int) -> None:
        for _ in range(moves):
            if not self.has_reset or self.closed or not self.twin.agents:
                with pytest.raises(RuntimeError):
                    self.env.step(0)
                return
            agent = self.twin.agent_selection
            action = None if self.twin.terminations[agent] or self.twin.truncations[agent] else 0
            self.env.step(action)
            self.twin.step(action)
            if not self.twin.unwrapped.agents:
                return  # the episode just ended: leave the done agents' None steps to come

    def done_agent_selected(self) -> bool:
        if not self.has_reset or self.closed or not self.twin.agents:
            return False
        agent = self.twin.agent_selection
        return bool(self.twin.terminations[agent] or self.twin.truncations[agent])

    @precondition(lambda self: self.done_agent_selected())
    @rule(action=st.sampled_from([0, 1, "a", np.int64(0)]))
    def done_agent_acts(self, action: Any) -> None:
        before = self.snapshot()
        with pytest.raises(ValueError, match="takes None"):
            self.env.step(action)
        assert self.snapshot() == before

    @rule(action=st.sampled_from([*BAD_ACTIONS, "done-agent-0"]))
    def bad_action(self, action: Any) -> None:
        before = self.snapshot()
        if not self.has_reset or self.closed or not self.twin.agents:
            error: type[Exception] = RuntimeError
        else:
            agent = self.twin.agent_selection
            done = self.twin.terminations[agent] or self.twin.truncations[agent]
            marker = isinstance(action, str) and action == "done-agent-0"
            if (action is None and done) or (marker and not done):
                return  # a legal step, not a bad one
            action, error = (0 if marker else action), ValueError
        with pytest.raises(error):
            self.env.step(action)
        assert self.snapshot() == before

    @rule()
    def close(self) -> None:
        self.env.close()
        self.twin.close()
        self.closed = True

    @rule(go_on_with_the_copy=st.booleans())
    def deepcopy(self, go_on_with_the_copy: bool) -> None:
        copied = copy.deepcopy(self.env)
        assert self.snapshot(copied) == self.snapshot()
        if go_on_with_the_copy:
            self.env = copied

    def snapshot(self, env: Any = None) -> tuple[Any, ...]:
        env = self.env if env is None else env
        if not self.has_reset:
            return ()
        inner = env.unwrapped
        return (
            env.agent_selection,
            tuple(env.agents),
            dict(env.terminations),
            dict(env.truncations),
            dict(env._cumulative_rewards),
            tuple(sorted(env.env._actions.items())),
            world_state(inner),
        )

    @invariant()
    def agrees_with_the_twin(self) -> None:
        if not getattr(self, "has_reset", False):
            return
        check_world(self.env.unwrapped)
        assert self.snapshot() == self.snapshot(self.twin)
        for agent in self.env.agents:
            assert self.env.observe(agent).tobytes() == self.twin.observe(agent).tobytes()


FAST = settings(max_examples=25, stateful_step_count=25, deadline=None, database=None,
                derandomize=True, suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
SLOW = settings(max_examples=100, stateful_step_count=40, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow])  # fmt: skip


@pytest.mark.parametrize("machine", [ParallelCalls, AECCalls], ids=["parallel", "aec"])
def test_call_orders(machine: type[RuleBasedStateMachine]) -> None:
    run_state_machine_as_test(machine, settings=FAST)


@pytest.mark.slow
@pytest.mark.parametrize("machine", [ParallelCalls, AECCalls], ids=["parallel", "aec"])
def test_call_orders_long(machine: type[RuleBasedStateMachine]) -> None:
    run_state_machine_as_test(machine, settings=SLOW)
