"""The Object-Sorting Task as a PettingZoo ParallelEnv; the env card is in ``ost_env.ost_v0``."""

from __future__ import annotations

import copy
from collections import Counter
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import ParallelEnv

from ost_env.calls import check_options, check_seed
from ost_env.capabilities.sensing import objects_within
from ost_env.channel import Channel
from ost_env.config import OSTConfig
from ost_env.events import (
    CONDITIONS,
    LARGE,
    SMALL,
    TIMERS,
    ConditionFn,
    check_script,
    condition_table,
)
from ost_env.modules import (
    BEHAVIOURS,
    Behaviour,
    CooperationModule,
    MotionModule,
    SearchModule,
    Services,
)
from ost_env.modules.behaviour import COMMITTED
from ost_env.observation import object_fields, robot_layout
from ost_env.observer import Observer
from ost_env.oracle import DeadlockOracle
from ost_env.validation import check_actions
from ost_env.world.generator import generate_objects, robot_starts
from ost_env.world.layout import partition
from ost_env.world.physics import DELIVERED, World
from protocols.agent import Agent
from protocols.errors import ScriptError
from protocols.loader import load
from protocols.manager import ProtocolManager
from protocols.messages import Job
from protocols.model import Event, State
from protocols.protocol_set import Script


class OSTParallelEnv(ParallelEnv[str, NDArray[np.float32], int]):
    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["human", "rgb_array"],
        "name": "object_sorting_v0",
        "is_parallelizable": True,
        "render_fps": 10,
    }

    def __init__(self, **config: Any) -> None:
        self.config = OSTConfig.from_dict(config)
        cfg = self.config
        try:
            self.script: Script = load(cfg.script)
        except ScriptError as exc:
            raise ValueError(f"script={cfg.script!r} cannot be used:\n{exc}") from None
        check_script(self.script)
        self.render_mode = cfg.render_mode
        self.max_cycles = cfg.max_cycles
        self.possible_agents = [f"robot_{i}" for i in range(cfg.n_robots)]
        self.agents: list[str] = []
        self.states: tuple[State, ...] = self.script.default.states
        self.layout = robot_layout(tuple(s.name for s in self.states))
        obs_space = self.layout.space()
        act_space = spaces.Discrete(1)
        self.observation_spaces = {a: obs_space for a in self.possible_agents}
        self.action_spaces = {a: act_space for a in self.possible_agents}
        n_obj = len(cfg.objects) if cfg.objects is not None else cfg.n_objects
        obj_size = sum(f.size for f in object_fields())
        size = cfg.n_robots * self.layout.size + n_obj * obj_size
        self.state_space = spaces.Box(0.0 if size == 0 else -1.0, 1.0, (size,), np.float32)
        self._behaviour = {s: BEHAVIOURS[s.name] for s in self.states}
        self._reset_done = False
        self._closed = False
        self.seed_used: int | None = None
        self._renderer: Any = None
        self._observations: dict[str, NDArray[np.float32]] | None = None

    # -- PettingZoo API --------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Space[Any]:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, NDArray[np.float32]], dict[str, dict[str, Any]]]:
        seed = check_seed(seed)
        check_options(options)  # accepted and ignored: no option is defined
        cfg = self.config
        rng = np.random.default_rng(seed)
        params = cfg.physics
        rects = partition(cfg.n_robots, params.area_width, params.area_height)
        starts = robot_starts(params, rects)
        if cfg.objects is not None:
            objects = list(cfg.objects)
        else:  # may raise (an area too crowded): before anything of the env has changed
            objects = generate_objects(
                rng, cfg.n_objects, cfg.n_max, params, starts, depots=cfg.depots
            )
        self.seed_used = seed
        self.rng = rng
        self.tick = 0
        self.rects = rects
        self._objects = tuple(objects)
        self.world = World(params, starts, objects)
        self.channel = Channel(cfg.n_robots, cfg.latency, record=cfg.record_trace)
        self.search = SearchModule(params, rects)
        self.motion = MotionModule(self.world, self.search)
        self.cooperation = CooperationModule(
            cfg.n_robots, cfg.wait_timeout_ticks, cfg.blocked_timeout_ticks
        )
        self.services = Services(
            self.world, self.channel, self.motion, self.search, clock=lambda: self.tick
        )
        self.manager = ProtocolManager(
            self.script, cfg.n_robots, self.services, priority=cfg.priority, record=cfg.record_trace
        )
        self.robots = self.manager.agents
        self.observer = Observer(
            self.layout,
            self.states,
            cfg.largest_n or cfg.n_max,
            cfg.wait_timeout_ticks,
            cfg.n_robots,
        )
        self.oracle = DeadlockOracle(self.world.n_objects)
        self._conditions = condition_table(
            self.search,
            self.motion,
            self.cooperation,
            self.robots,
            self._behaviour,
            clock=lambda: self.tick,
        )
        self._cond_cache: dict[tuple[int, State], tuple[tuple[Event, ConditionFn], ...]] = {}
        self.delivered = 0
        self.state_ticks: Counter[str] = Counter()
        self.agents = self.possible_agents[:]
        self._reset_done = True
        self._closed = False  # reset() reopens a closed env
        self._observations = None
        observations = self._observe()
        infos = {a: self._robot_info(i) for i, a in enumerate(self.agents)}
        if self.render_mode == "human":
            self.render()
        return observations, infos

    def step(
        self, actions: Mapping[str, Any]
    ) -> tuple[
        dict[str, NDArray[np.float32]],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        self._check_actions(actions)
        self.tick += 1
        self._run_modules()
        self._simulate(self._navigate())
        delivered_now = len(self.world.delivered_this_step)
        self.delivered += delivered_now
        self._update_oracle()
        for agent in self.robots:
            self.state_ticks[agent.state.name] += 1
        reward = delivered_now * self.config.delivery_reward - self.config.tick_cost
        done = self.delivered == self.world.n_objects
        truncated = not done and self.tick >= self.max_cycles
        observations = self._observe()
        names = self.agents
        rewards = {a: float(reward) for a in names}
        terminations = {a: bool(done) for a in names}
        truncations = {a: bool(truncated) for a in names}
        components = {
            "delivered": delivered_now,
            "delivery_reward": delivered_now * self.config.delivery_reward,
            "tick_cost": -self.config.tick_cost,
        }
        infos = {}
        for i, a in enumerate(names):
            info = self._robot_info(i)
            info["reward_components"] = dict(components)
            infos[a] = info
        if done or truncated:
            record = self.episode_record()
            for a in names:
                infos[a]["episode"] = copy.deepcopy(record)
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def state(self) -> NDArray[np.float32]:
        if not self._reset_done:
            raise RuntimeError("call reset() before state()")
        robots = self.observer.observe(self.world, self.robots, self.search, self.tick, self._seen)
        objects = self.observer.objects(self.world)
        return np.concatenate([robots.ravel(), objects.ravel()]).astype(np.float32)

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn("render() called without a render_mode; set render_mode")
            return None
        if self._closed:
            raise RuntimeError("the env is closed; call reset() to reopen it before render()")
        if not self._reset_done:
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            from ost_env.render import Renderer

            self._renderer = Renderer(self.render_mode, self.config)
        return self._renderer.draw(self)

    def scene(self) -> tuple[Any, ...]:
        """The object specs of this episode (explicit or generated), as built by reset()."""
        return self._objects

    def trace(self) -> list[dict[str, Any]]:
        """Every fired rule and message so far (needs ``record_trace=True``)."""
        from ost_env.trace import records

        return records(self)

    @property
    def closed(self) -> bool:
        """Whether close() was called since the last reset(); step() and render() then raise."""
        return self._closed

    def close(self) -> None:
        """Release the renderer; step() and render() raise until reset() reopens the env."""
        self._closed = True
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- the step pipeline -----------------------------------------------------------------
    def _run_modules(self) -> None:
        """Messages, then conditions, then sensed events, robot by robot in index order."""
        engine = self.manager.engine
        inboxes = self.channel.deliver(self.tick)
        self.motion.new_tick(self.robots)
        for robot, agent in enumerate(self.robots):
            state = agent.state
            if inboxes[robot]:
                engine.deliver(agent, inboxes[robot])
            for event, holds in self._conditions_of(agent):
                if holds(robot, agent) and engine.raise_event(agent, event):
                    if event in TIMERS:
                        self.cooperation.fired(robot, self.tick)
                    break
            if LARGE in agent.row or SMALL in agent.row:
                self._sense(robot, agent)
            if agent.state != state:
                self.motion.state_changed()

    def _sense(self, robot: int, agent: Agent) -> None:
        obj = self.search.sensed(self.world, robot, self._seen, self._claimed)
        if obj < 0:
            return
        n = int(self.world.object_n[obj])
        x, y = self.world.object_positions[obj].tolist()
        job = Job(obj, (x, y), n, robot, self.tick)
        self.manager.engine.raise_event(agent, LARGE if n > 1 else SMALL, job)

    def _claimed(self) -> set[int]:
        """Objects some robot is committed to now."""
        behaviour = self._behaviour
        return {
            a.memory.job.object_id
            for a in self.robots
            if a.memory.job is not None and behaviour[a.state] in COMMITTED
        }

    def _navigate(self) -> NDArray[np.float64]:
        """Each robot's behaviour becomes a goal, and the goals desired velocities."""
        behaviours = [self._behaviour[a.state] for a in self.robots]
        sweep = Behaviour.SWEEP
        self.search.sweep(
            self.world.robot_positions, [r for r, b in enumerate(behaviours) if b is sweep]
        )
        return self.motion.plan(self.robots, behaviours)

    def _simulate(self, velocities: NDArray[np.float64]) -> None:
        self.world.step(velocities)

    def _update_oracle(self) -> None:
        behaviour = self._behaviour
        committed = []
        for agent in self.robots:
            job = agent.memory.job
            if job is None or behaviour[agent.state] not in COMMITTED:
                self.oracle.update_free()  # a free robot: no deadlock, nothing to count
                return
            committed.append(job.object_id)
        world = self.world
        self.oracle.update(np.array(committed, dtype=np.int64), world.object_n, world.object_moving)

    def _observe(self) -> dict[str, NDArray[np.float32]]:
        world = self.world
        # What every robot senses now; the search module uses it on the next tick, before the
        # world moves again.
        self._seen = objects_within(
            world.robot_positions,
            world.object_positions,
            world.object_radii,
            world.params.sensing_radius,
            world.object_status != DELIVERED,
        )
        rows = self.observer.observe(world, self.robots, self.search, self.tick, self._seen)
        return {a: rows[i].copy() for i, a in enumerate(self.possible_agents)}

    # -- events ----------------------------------------------------------------------------
    def _conditions_of(self, agent: Agent) -> tuple[tuple[Event, ConditionFn], ...]:
        key = (id(agent.protocol), agent.state)
        found = self._cond_cache.get(key)
        if found is None:
            found = tuple((e, self._conditions[e]) for e in CONDITIONS if e in agent.row)
            self._cond_cache[key] = found
        return found

    # -- validation ------------------------------------------------------------------------
    def _check_actions(self, actions: Mapping[str, Any]) -> None:
        self._check_can_step()
        check_actions(self.agents, self.action_spaces, actions)

    def check_action(self, agent: str, action: Any) -> None:
        """Raise as step() would for ``agent``'s action alone; changes nothing (the AEC form's
        per-agent check)."""
        self._check_can_step()
        if agent not in self.agents:
            raise ValueError(f"unknown agent {agent!r}; agents are {self.agents}")
        check_actions([agent], self.action_spaces, {agent: action})

    def _check_can_step(self) -> None:
        if self._closed:
            raise RuntimeError("the env is closed; call reset() to reopen it before step()")
        if not self._reset_done:
            raise RuntimeError("call reset() before step()")
        if not self.agents:
            raise RuntimeError("the episode has ended; call reset() before step()")

    # -- infos and records -----------------------------------------------------------------
    def _robot_info(self, robot: int) -> dict[str, Any]:
        agent = self.robots[robot]
        rule = agent.last_rule
        return {"state": agent.state.name, "last_rule": rule.label if rule else None}

    def episode_record(self) -> dict[str, Any]:
        """The episode so far: completion, ticks, deliveries, messages, deadlocks, state time."""
        return {
            "completed": self.delivered == self.world.n_objects,
            "ticks": self.tick,
            "seconds": self.tick * self.config.dt,
            "delivered": self.delivered,
            "n_objects": self.world.n_objects,
            "messages": dict(sorted(self.channel.sent_by_kind.items())),
            "messages_total": sum(self.channel.sent_by_kind.values()),
            "deadlocks_entered": self.oracle.entered,
            "deadlocks_resolved": self.oracle.resolved,
            "deadlocks_unresolved": self.oracle.unresolved,
            "deadlocked_ticks": self.oracle.ticks,
            "time_in_state": {s.name: self.state_ticks.get(s.name, 0) for s in self.states},
            "script": self.script.name,
            "config_digest": self.config.digest(),
        }
