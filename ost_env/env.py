"""The Object-Sorting Task as a PettingZoo ParallelEnv; the env card is in ``ost_env.ost_v0``."""

from __future__ import annotations

import copy
import dataclasses
import time
from collections import Counter
from collections.abc import Generator, Mapping
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import ParallelEnv

from ost_env.calls import SeedStream, check_options, check_seed, episode_seed
from ost_env.capabilities.sensing import objects_within
from ost_env.channel import Channel
from ost_env.closing import release_on_completion
from ost_env.config import OSTConfig
from ost_env.decision_channel import Batch, DecisionChannel, check_learnable
from ost_env.decision_space import MOTION_KIND, SEARCH_KIND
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
    Behaviour,
    CooperationModule,
    MotionModule,
    SearchModule,
    Services,
)
from ost_env.modules.behaviour import COMMITTED, behaviours_of
from ost_env.modules.search import grid_shape
from ost_env.observation import object_fields, robot_layout
from ost_env.observer import Observer
from ost_env.oracle import DeadlockOracle
from ost_env.stalls import StallDetector, object_progress, stall_threshold
from ost_env.validation import check_actions
from ost_env.world.generator import generate_objects, robot_starts
from ost_env.world.layout import partition
from ost_env.world.physics import DELIVERED, World
from protocols.agent import Agent
from protocols.decisions import DecisionPoint, Place
from protocols.engine import Steps
from protocols.errors import ScriptError
from protocols.loader import load
from protocols.manager import ProtocolManager
from protocols.messages import Job
from protocols.model import Event, State
from protocols.protocol_set import Script

_FIELDS = tuple(f.name for f in dataclasses.fields(OSTConfig) if f.name != "extra")

StepResult = tuple[
    dict[str, Any], dict[str, float], dict[str, bool], dict[str, bool], dict[str, dict[str, Any]]
]
"""observations, rewards, terminations, truncations, infos"""

Tick = Generator[Batch, dict[int, object], None]
"""One tick's pipeline: yields each batch of learned decisions, receives their choices."""

EPISODE_KEY = "ost_episode"
"""The infos key of the episode record with ``record_in_infos`` (``"episode"`` is Gymnasium's
and SB3's monitors')."""

PHASES = ("modules", "navigation", "physics", "observation")
"""The phases ``phase_seconds`` times, when ``time_phases`` is on."""


class OSTParallelEnv(ParallelEnv[str, Any, Any]):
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
        check_learnable(self.script, cfg)
        self.render_mode = cfg.render_mode
        self.max_cycles = cfg.max_cycles
        self.possible_agents = [f"robot_{i}" for i in range(cfg.n_robots)]
        self.agents: list[str] = []
        self.states: tuple[State, ...] = self.script.default.states
        self.layout = robot_layout(tuple(s.name for s in self.states))
        sets = (self.script.default, *self.script.protocol_sets.values())
        self.state_names: tuple[str, ...] = tuple(
            dict.fromkeys(s.name for p in sets for s in p.states)
        )
        """Names of the states ``infos[agent]["state"]`` indexes."""
        self.rule_labels: tuple[str, ...] = tuple(
            dict.fromkeys(r.label for p in sets for r in p.rules)
        )
        """Labels of the rules ``infos[agent]["last_rule"]`` indexes (-1: none fired yet)."""
        self._state_index = {name: i for i, name in enumerate(self.state_names)}
        self._rule_index = {label: i for i, label in enumerate(self.rule_labels)}
        self.learned = cfg.learned
        params = cfg.physics
        rects = partition(cfg.n_robots, params.area_width, params.area_height)
        rows, cols = grid_shape(params, rects)
        self.decisions = DecisionChannel(cfg, self.layout, cells=rows * cols)
        obs_space = self.decisions.observation_space
        act_space = self.decisions.action_space
        self.observation_spaces = {a: obs_space for a in self.possible_agents}
        self.action_spaces = {a: act_space for a in self.possible_agents}
        n_obj = len(cfg.objects) if cfg.objects is not None else cfg.n_objects
        obj_size = sum(f.size for f in object_fields())
        size = cfg.n_robots * self.layout.size + n_obj * obj_size
        self.state_space = spaces.Box(0.0 if size == 0 else -1.0, 1.0, (size,), np.float32)
        self._behaviour = behaviours_of(self.script)  # declared by the script, per state
        self._reset_done = False
        self._closed = False
        self.seed_used: int | None = None
        """The episode's seed (drawn by reset(seed=None)); None before the first reset."""
        self._seeds: SeedStream | None = None  # the next unseeded reset's seed comes from it
        self._renderer: Any = None
        self._tick_steps: Tick | None = None  # the tick in progress, paused on a batch
        self._log: list[dict[int, object]] = []
        self.time_phases = False
        """Set True to accumulate each phase's seconds in ``phase_seconds`` (benchmarks)."""
        self.phase_seconds: dict[str, float] = dict.fromkeys(PHASES, 0.0)

    # -- PettingZoo API --------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Space[Any]:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space[Any]:
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, NDArray[np.float32]], dict[str, dict[str, Any]]]:
        seed, seeds = episode_seed(check_seed(seed), self._seeds)  # kept for copies
        check_options(options)  # accepted and ignored: no option is defined
        cfg = self.config
        rng = np.random.default_rng(seed)
        params = cfg.physics
        rects = partition(cfg.n_robots, params.area_width, params.area_height)
        starts = robot_starts(params, rects)
        search = SearchModule(params, rects)  # may raise (too many cells): before any change
        if cfg.objects is not None:
            objects = list(cfg.objects)
        else:  # may raise (an area too crowded): before anything of the env has changed
            objects = generate_objects(
                rng, cfg.n_objects, cfg.n_max, params, starts, depots=cfg.depots
            )
        self.seed_used = seed
        self._seeds = seeds
        self.rng = rng
        self.tick = 0
        self.rects = rects
        self._objects = tuple(objects)
        self.world = World(params, starts, objects)
        self.channel = Channel(cfg.n_robots, cfg.latency, record=cfg.record_trace)
        self.search = search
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
        for robot in self.learned.get("cooperation", ()):
            self.manager.bind(robot, "cooperation", "learned")
        self.robots = self.manager.agents
        self.observer = Observer(
            self.layout,
            self.states,
            cfg.largest_n or cfg.n_max,
            cfg.wait_timeout_ticks,
            cfg.n_robots,
        )
        self.oracle = DeadlockOracle(self.world.n_objects, self.channel)
        self.stall_detector = StallDetector(
            cfg.n_robots,
            self.world.object_positions,
            self.world.object_destinations,
            threshold=stall_threshold(cfg),
            object_eps=object_progress(cfg),
        )
        self._conditions = condition_table(
            self.search,
            self.motion,
            self.cooperation,
            self.robots,
            self._behaviour,
            clock=lambda: self.tick,
        )
        self._cond_cache: dict[tuple[int, str], tuple[tuple[Event, ConditionFn], ...]] = {}
        self.delivered = 0
        self.state_ticks: Counter[str] = Counter()
        self.agents = self.possible_agents[:]
        self._reset_done = True
        self._closed = False  # reset() reopens a closed env
        self._tick_steps = None
        self._log = []  # every step's checked answers, for copies
        self._delivered_last = 0
        self.decisions.clear()
        self._sense_all()
        observations = self._observe()
        infos = {a: self._robot_info(i, 0, 0) for i, a in enumerate(self.agents)}
        if self.render_mode == "human":
            self.render()
        return observations, infos

    def step(self, actions: Mapping[str, Any]) -> StepResult:
        answers = self._check_actions(actions)
        self._log.append(answers)
        return self._play(answers)

    def _play(self, answers: dict[int, object]) -> StepResult:
        """The step itself, on already checked answers (a copy replays these)."""
        ticks, delivered_now = self._advance(answers)
        reward = delivered_now * self.config.delivery_reward - ticks * self.config.tick_cost
        done = self.delivered == self.world.n_objects and self._tick_steps is None
        truncated = not done and self.tick >= self.max_cycles and self._tick_steps is None
        observations = self._observe()
        names = self.agents
        rewards = {a: float(reward) for a in names}
        terminations = {a: bool(done) for a in names}
        truncations = {a: bool(truncated) for a in names}
        infos = {a: self._robot_info(i, ticks, delivered_now) for i, a in enumerate(names)}
        if done or truncated:
            if self.config.record_in_infos:
                record = self.episode_record()
                for a in names:
                    infos[a][EPISODE_KEY] = copy.deepcopy(record)
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def scripted_action(self, agent: str) -> Any:
        """The action that gives ``agent``'s pending decision the script's choice (the no-op
        when nothing is pending): a policy answering with it plays the scripted episode."""
        if not self._reset_done:
            raise RuntimeError("call reset() before scripted_action()")
        return self.decisions.scripted_action(self._robot_index(agent))

    def action_mask(self, agent: str) -> NDArray[np.int8]:
        """The discrete actions open to ``agent`` now (also in its observation)."""
        if not self._reset_done:
            raise RuntimeError("call reset() before action_mask()")
        return self.decisions.mask(self._robot_index(agent))

    def pending(self) -> dict[str, DecisionPoint]:
        """The learned decisions waiting for this step's actions, by agent."""
        return {self.possible_agents[r]: p for r, p in self.decisions.pending.items()}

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

    # -- copies ----------------------------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        """A copy (pickle, cloudpickle, deepcopy) is rebuilt from the config and replayed from
        the seed and every step's answers: the tick in progress is a paused generator, and a
        restored pymunk space drifts from the original (engineering.md). Calls made on
        ``env.manager`` between steps are not replayed."""
        return {
            "config": {f: getattr(self.config, f) for f in _FIELDS},
            "reset": self._reset_done,
            "seed": self.seed_used,
            "seeds": self._seeds,
            "log": list(self._log),
            "time_phases": self.time_phases,
            "closed": self._closed,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["config"])  # type: ignore[misc]
        if state["reset"]:
            self.reset(seed=state["seed"])
            human, self.render_mode = self.render_mode, None  # no window while replaying
            for answers in state["log"]:
                self._log.append(answers)
                self._play(answers)
            self.render_mode = human
        self._seeds = state["seeds"]  # the copy's next unseeded reset is the original's
        self.time_phases = state["time_phases"]
        self._closed = state["closed"]  # a copy of a closed env is closed too

    # -- the step pipeline -----------------------------------------------------------------
    def _advance(self, answers: dict[int, object]) -> tuple[int, int]:
        """Answer the pending batch, then run the tick pipeline until the next batch of learned
        decisions, the end of the tick (``step_mode="tick"``) or the episode's end. Returns the
        ticks completed and the objects delivered meanwhile."""
        ticks = delivered = 0
        decision_mode = self.config.step_mode == "decision"
        while True:
            if self._tick_steps is None:
                if ticks and not decision_mode:  # tick mode: one tick per step
                    break
                self._tick_steps = self._tick()
                batch = next(self._tick_steps, None)
            else:
                try:
                    batch = self._tick_steps.send(answers)
                except StopIteration:
                    batch = None
            if batch is not None:
                self.decisions.pending = {p.robot: p for p in batch}
                break
            self._tick_steps = None
            self.decisions.pending = {}
            ticks += 1
            delivered += self._delivered_last
            if self._over():
                break
            if not decision_mode:
                break
        return ticks, delivered

    def _over(self) -> bool:
        return self.delivered == self.world.n_objects or self.tick >= self.max_cycles

    def _tick(self) -> Generator[Batch, dict[int, object], None]:
        """One tick: messages, conditions and sensing per robot, then navigation, physics and
        sensing. Yields where a learned decision is raised; nothing else moves meanwhile."""
        self.tick += 1
        t = time.perf_counter() if self.time_phases else 0.0
        yield from self._run_modules()
        t = self._lap("modules", t)
        velocities = yield from self._navigate()
        t = self._lap("navigation", t)
        self._simulate(velocities)
        t = self._lap("physics", t)
        self._delivered_last = len(self.world.delivered_this_step)
        self.delivered += self._delivered_last
        self._update_oracle()
        motion = self.motion  # the goals it navigated to this tick: progress is measured on them
        self.stall_detector.update(
            self.world.robot_positions, motion.goals, motion.active, self.world.object_positions
        )
        for agent in self.robots:
            self.state_ticks[agent.state.name] += 1
        if self._delivered_last and self.delivered == self.world.n_objects:
            yield from release_on_completion(self)  # no next tick will see the last delivery
        self._sense_all()
        self._lap("observation", t)

    def _lap(self, phase: str, start: float) -> float:
        if not self.time_phases:
            return 0.0
        now = time.perf_counter()
        self.phase_seconds[phase] += now - start
        return now

    def _decide(self, steps: Steps) -> Generator[Batch, dict[int, object], bool]:
        """Run an engine step generator, handing each learned decision out as a batch of one."""
        try:
            point = next(steps)
            while True:
                answers = yield [point]
                point = steps.send(answers[point.robot])
        except StopIteration as done:
            return bool(done.value)

    def _run_modules(self) -> Generator[Batch, dict[int, object], None]:
        """Messages, then conditions, then sensed events, robot by robot in index order."""
        engine = self.manager.engine
        inboxes = self.channel.deliver(self.tick)
        self.motion.new_tick(self.robots, self._behaviour)
        for robot, agent in enumerate(self.robots):
            state = agent.state
            if inboxes[robot]:
                yield from self._decide(engine.deliver_steps(agent, inboxes[robot]))
            for event, holds in self._conditions_of(agent):
                if holds(robot, agent) and (
                    yield from self._decide(engine.raise_steps(agent, event))
                ):
                    if event in TIMERS:
                        self.cooperation.fired(robot, self.tick)
                    break
            if LARGE in agent.row or SMALL in agent.row:
                yield from self._sense(robot, agent)
            if agent.state != state:
                self.motion.state_changed()

    def _sense(self, robot: int, agent: Agent) -> Generator[Batch, dict[int, object], None]:
        obj = self.search.sensed(self.world, robot, self._seen, self.claimed)
        if obj < 0:
            return
        n = int(self.world.object_n[obj])
        x, y = self.world.object_positions[obj].tolist()
        job = Job(obj, (x, y), n, robot, self.tick)
        event = LARGE if n > 1 else SMALL
        yield from self._decide(self.manager.engine.raise_steps(agent, event, job))

    def claimed(self) -> set[int]:
        """Objects some robot is committed to now (its state's behaviour goes to or carries its
        job's object): privileged, every robot's commitment read centrally."""
        behaviour = self._behaviour
        return {
            a.memory.job.object_id
            for a in self.robots
            if a.memory.job is not None and behaviour[a.state] in COMMITTED
        }

    def _navigate(self) -> Generator[Batch, dict[int, object], NDArray[np.float64]]:
        """Each robot's behaviour becomes a goal, grasps are made, and the goals become
        velocities (a learned motion module's robots give theirs)."""
        behaviours = [self._behaviour[a.state] for a in self.robots]
        sweep = Behaviour.SWEEP
        sweeping = [r for r, b in enumerate(behaviours) if b is sweep]
        if self.learned.get("search"):
            yield from self._search(sweeping)
        else:
            self.search.sweep(self.world.robot_positions, sweeping)
        self.motion.grasp(self.robots, behaviours)
        velocities = self.motion.plan(self.robots, behaviours)
        learned = self.learned.get("motion")
        if learned:
            speed = self.world.params.speed
            active = self.motion.active
            batch = [
                DecisionPoint(
                    robot=r,
                    module="motion",
                    kind=MOTION_KIND,
                    tick=self.tick,
                    options=(),
                    scripted=(velocities.item(r, 0) / speed, velocities.item(r, 1) / speed),
                )
                for r in sorted(learned)
                if active[r]
            ]
            if batch:
                answers = yield batch
                for point in batch:
                    answer: Any = answers[point.robot]
                    velocities[point.robot, 0] = answer[0] * speed
                    velocities[point.robot, 1] = answer[1] * speed
        return velocities

    def _search(self, sweeping: list[int]) -> Generator[Batch, dict[int, object], None]:
        """The search phase with a learned search module: each sweeping robot that needs a new
        target cell gets the scripted one, or, if its search is learned, the policy's."""
        search, learned = self.search, self.learned["search"]
        search.update(self.world.robot_positions, sweeping)
        batch = []
        for r in sweeping:
            if not search.needs_target(r):
                continue
            cell = search.scripted_target(r)
            if r not in learned:
                search.set_target(r, cell)
                continue
            centres = search.cell_centres(r).tolist()
            open_cells = np.flatnonzero(~search.covered_of(r)).tolist()
            options = tuple(Place(k, (centres[k][0], centres[k][1])) for k in open_cells)
            batch.append(
                DecisionPoint(
                    robot=r,
                    module="search",
                    kind=SEARCH_KIND,
                    tick=self.tick,
                    options=options,
                    scripted=cell,
                )
            )
        if batch:
            answers = yield batch
            for point in batch:
                search.set_target(point.robot, answers[point.robot])  # type: ignore[arg-type]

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

    def _sense_all(self) -> None:
        """What every robot senses now; the search module uses it on the next tick, before the
        world moves again."""
        world = self.world
        self._seen = objects_within(
            world.robot_positions,
            world.object_positions,
            world.object_radii,
            world.params.sensing_radius,
            world.object_status != DELIVERED,
        )

    def _observe(self) -> dict[str, Any]:
        world = self.world
        rows = self.observer.observe(world, self.robots, self.search, self.tick, self._seen)
        return self.decisions.observe(rows, self)

    # -- events ----------------------------------------------------------------------------
    def _conditions_of(self, agent: Agent) -> tuple[tuple[Event, ConditionFn], ...]:
        key = (id(agent.protocol), agent.state.name)  # a str's hash is cached, a State's is not
        found = self._cond_cache.get(key)
        if found is None:
            found = tuple((e, self._conditions[e]) for e in CONDITIONS if e in agent.row)
            self._cond_cache[key] = found
        return found

    # -- validation ------------------------------------------------------------------------
    def _check_actions(self, actions: Mapping[str, Any]) -> dict[int, object]:
        self._check_can_step()
        if not self.learned:
            check_actions(self.agents, self.action_spaces, actions)
            return {}
        return self.decisions.check(self.agents, actions)

    def check_action(self, agent: str, action: Any) -> None:
        """Raise as step() would for ``agent``'s action alone; changes nothing (the AEC form's
        per-agent check)."""
        self._check_can_step()
        if agent not in self.agents:
            raise ValueError(f"unknown agent {agent!r}; agents are {self.agents}")
        if not self.learned:
            check_actions([agent], self.action_spaces, {agent: action})
        else:
            self.decisions.check([agent], {agent: action})

    def _check_can_step(self) -> None:
        if self._closed:
            raise RuntimeError("the env is closed; call reset() to reopen it before step()")
        if not self._reset_done:
            raise RuntimeError("call reset() before step()")
        if not self.agents:
            raise RuntimeError("the episode has ended; call reset() before step()")

    def _robot_index(self, agent: str) -> int:
        try:
            return self.possible_agents.index(agent)
        except ValueError:
            raise ValueError(
                f"unknown agent {agent!r}; agents are {self.possible_agents}"
            ) from None

    # -- infos and records -----------------------------------------------------------------
    def _robot_info(self, robot: int, ticks: int, delivered: int) -> dict[str, Any]:
        """The step's infos of one robot: numbers only, the same keys from ``reset()`` on."""
        agent = self.robots[robot]
        rule = agent.last_rule
        return {
            "state": self._state_index[agent.state.name],
            "last_rule": self._rule_index[rule.label] if rule else -1,
            "ticks": ticks,
            "decision": self.decisions.kind_index(robot),
            "delivered": delivered,
            "delivery_reward": delivered * self.config.delivery_reward,
            "tick_cost": -ticks * self.config.tick_cost,
        }

    def episode_record(self) -> dict[str, Any]:
        """The episode so far: completion, ticks, deliveries, messages, deadlocks, state time."""
        return {
            "completed": self.delivered == self.world.n_objects,
            "ticks": self.tick,
            "seconds": round(self.tick * self.config.dt, 9),  # 157.2, not 157.20000000000002
            "delivered": self.delivered,
            "n_objects": self.world.n_objects,
            "messages": dict(sorted(self.channel.sent_by_kind.items())),
            "messages_total": sum(self.channel.sent_by_kind.values()),
            "deadlocks_entered": self.oracle.entered,
            "deadlocks_resolved": self.oracle.resolved,
            "deadlocks_unresolved": self.oracle.unresolved,
            "deadlocked_ticks": self.oracle.ticks,
            "deadlocks_transient": self.oracle.transient,
            **self.stall_detector.record(),
            "time_in_state": {s.name: self.state_ticks.get(s.name, 0) for s in self.states},
            "script": self.script.name,
            "learned_modules": {m: list(r) for m, r in self.config.learned_modules},
            "step_mode": self.config.step_mode,
            "config_digest": self.config.digest(),
        }
