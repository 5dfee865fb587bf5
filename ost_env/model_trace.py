"""An env episode checked step by step against the model ``protocols verify`` explores.

The verifier's claims hold for the env only if every step the env takes is a step of the
abstract system (``protocols.verify.model.System``). :class:`ModelTrace` watches a real
episode: it reads the env's state as an abstract state key (each robot's FSA state, deferred
messages and memory as the verifier encodes them, whether it has swept its subarea and reached
where its behaviour takes it, which objects are delivered, the messages in flight per
(sender, receiver) pair) before and after every engine call of the modules phase (a robot's
messages of the tick, a condition that fired, a sensed object) and between ticks (the world:
arrivals, finished sweeps, deliveries). Each change must be what the model's transitions of
that kind can do:

- a robot's messages: a sequence of ``deliver s r`` steps of that robot, one per message;
- a condition or a sensed object: one ``cond r`` or ``sense r`` step;
- the world: a sequence of ``arrive``, ``swept`` and ``transport`` steps;

and a robot's step may end with its ``arrive`` (a new destination where it already stands).

With a timed model (:class:`~protocols.verify.timed.TimedSystem`, e.g. ``any_timing=True``)
one model ``tick`` also passes between two env ticks, before the world's steps of the tick that
ended (the env's physics follows its robots' steps): every matching path must allow it, so each
message is delivered at its latency, each robot's messages come before its conditions, and a
timeout fires only where the model's clock allows.

Anything else is a :class:`Departure`, with the tick, the robot and the two abstract states:
a behaviour of the env the model leaves out, which would make a verdict say nothing about it.
Only the default ``index`` priority is modelled (a fixed order; the verifier covers every fixed
order).
"""

from __future__ import annotations

import functools
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ost_env.world.physics import DELIVERED
from protocols.agent import Agent
from protocols.engine import Steps
from protocols.messages import Message
from protocols.model import Event
from protocols.verify.model import Key, System
from protocols.verify.step import R_ARRIVED, R_DEFERRED, R_JOB, R_STATE, left_after
from protocols.verify.timed import TimedSystem
from protocols.verify.world import MsgKey, Scene, job_key, receivers

if TYPE_CHECKING:
    from ost_env.env import OSTParallelEnv

WORLD_OPS = frozenset({"arrive", "swept", "deliver-o"})
ROBOT_OPS = frozenset({"arrive"})
"""With a robot's step: a robot whose new destination is where it stands arrives at once."""


@dataclass(frozen=True)
class Departure:
    """A step of the env that no sequence of the model's transitions of its kind makes."""

    tick: int
    robot: int  # -1: the world's step between ticks
    what: str  # "messages", "C-<name>", "sensed o<k>" or "world"
    before: Key
    after: Key

    def describe(self) -> str:
        lines = [f"tick {self.tick}, robot {self.robot}, {self.what}: no model step matches"]
        b, a = self.before, self.after
        for r, (x, y) in enumerate(zip(b[2], a[2], strict=True)):
            if x != y:
                lines.append(f"  robot {r}: {x}\n        -> {y}")
        if b[3] != a[3]:
            lines.append(f"  delivered: {b[3]} -> {a[3]}")
        if b[4] != a[4]:
            lines.append(f"  in flight: {b[4]}\n        -> {a[4]}")
        return "\n".join(lines)


@dataclass
class Conformance:
    """What :class:`ModelTrace` saw: how many env steps of each kind it checked, and the
    departures (at most ``keep`` of them are stored; ``count`` has them all)."""

    checked: dict[str, int] = field(default_factory=dict)
    departures: list[Departure] = field(default_factory=list)
    count: int = 0


class ModelTrace:
    """Attach to an env after ``reset`` (``ModelTrace(env)``); every later tick is checked.

    The env must run the scripted protocol with the ``index`` priority and one protocol set
    for all robots (what the verifier explores)."""

    def __init__(self, env: OSTParallelEnv, keep: int = 20, system: System | None = None) -> None:
        if env.config.priority != "index":
            raise ValueError(
                f"ModelTrace models the 'index' priority only, got {env.config.priority!r}"
            )
        if env.tick != 0:
            raise ValueError(f"attach ModelTrace right after reset (the env is at tick {env.tick})")
        self.env = env
        self.system = system or System(env.script, env.config.n_robots, approach_failures=True)
        self.keep = keep
        self.result = Conformance()
        self._n = env.config.n_robots
        self._ranks = tuple(range(self._n))  # the 'index' priority
        world = env.world
        origins = np.asarray(world.object_positions, dtype=np.float64)
        self._homes = tuple(_subarea(env.rects, x, y) for x, y in origins.tolist())
        self._needs = tuple(int(n) for n in world.object_n.tolist())
        self.scene = Scene(self._n, self._homes, self._needs)
        self._done_inbox: set[int] = set()  # robots whose messages of this tick were handled
        self._inboxes: list[list[Message]] = [[] for _ in range(self._n)]
        self._last: Key | None = None
        self._frontier: set[Key] = set()
        self._arrivals: list[tuple[object, bool]] = [(None, False)] * self._n
        # per robot: (behaviour, job) when last read, and the object of its own find it gave up
        self._held: list[tuple[str, Any]] = [("", None)] * self._n
        self._left: list[int | None] = [None] * self._n
        start = self.key()
        self._frontier = {(*start, self.system.blank_timing(start))}
        # a timed model (protocols.verify.timed) passes one tick between two of the env's
        self._timed = self.system if isinstance(self.system, TimedSystem) else None
        self._ticked = False
        engine = env.manager.engine
        engine.deliver_steps = self._wrap_deliver(engine.deliver_steps)  # type: ignore[method-assign]
        engine.raise_steps = self._wrap_raise(engine.raise_steps)  # type: ignore[method-assign]
        channel = env.channel
        channel.deliver = self._wrap_tick(channel.deliver)  # type: ignore[method-assign]

    # -- the env as an abstract state -----------------------------------------------------
    def key(self) -> Key:
        """The env's state now, as the first five parts of the model's state key (the sixth,
        the model's timers, is not a fact of the env)."""
        env = self.env
        stepper = self.system.stepper
        robots = []
        status = env.world.object_status
        delivered = tuple(bool(s == DELIVERED) for s in status.tolist())
        for r, agent in enumerate(env.robots):
            rk = self.system.codec.robot_key(
                agent, r, env.search.finished(r), False, ranks=self._ranks
            )
            # the model's fact, followed from the robot's job as the env changes it
            behaviour, job = self._held[r]
            left = left_after(behaviour, r, job, self._left[r], rk[R_JOB])
            if left is not None and delivered[left]:
                left = None
            self._held[r] = (stepper.behaviour[rk[R_STATE]], rk[R_JOB])
            self._left[r] = left
            # a deferred broadcast keeps its address (to others / to all); the model's copy is
            # addressed to the robot that holds it
            deferred = tuple((m[0], m[1], r, m[3], m[4]) for m in rk[R_DEFERRED])
            dest = stepper.dest(rk)
            # arrived once since its destination was set (the model's fact): a robot pushed off
            # the spot it reached has still arrived, and comes back
            was = self._arrivals[r]
            arrived = (was[0] == dest and was[1]) or self._arrived(r, dest)
            self._arrivals[r] = (dest, arrived)
            robots.append((rk[R_STATE], deferred, *rk[R_DEFERRED + 1 : R_ARRIVED], arrived, left))
        queues: dict[tuple[int, int], list[MsgKey]] = {}
        for to, box in enumerate(self._inboxes):  # due this tick, not handled yet: sent first
            if to not in self._done_inbox:
                for m in box:
                    queues.setdefault((m.sender, to), []).append(_key(m, to))
        for m in env.channel.in_flight:
            for to in receivers(m.sender, m.receiver, self._n):
                queues.setdefault((m.sender, to), []).append(_key(m, to))
        channels = tuple(sorted((s, r, tuple(q)) for (s, r), q in queues.items()))
        return (self._homes, self._needs, tuple(robots), delivered, channels)

    def _arrived(self, robot: int, dest: tuple[object, ...] | None) -> bool:
        env = self.env
        if dest is None:
            return False
        if dest[0] == "job":  # the env's own fact, behind the guard not-waiting-at-job
            return env.motion.job_reached(robot)
        point = env.search.home[robot] if dest[0] == "home" else env.search.resume[robot]
        return env.motion.at(robot, point)

    # -- checking -------------------------------------------------------------------------
    def _check(self, robot: int, what: str, kinds: frozenset[str], before: Key, after: Key) -> None:
        """Whether the model's steps of these kinds (of ``robot``, unless it is -1) lead from
        ``before`` to ``after``. The model's timers (which messages each robot's timeout waits
        for: key[5]) are its own; they are carried along every model path that matches the env
        so far (``_frontier``), and a timeout the env fires must be one the model allows."""
        name = what.split(" ")[0]
        self.result.checked[name] = self.result.checked.get(name, 0) + 1
        if before == after:
            return
        reached: set[Key] = set()
        for start in self._frontier:
            reached |= self._reaches(start, after, robot, kinds)
        if reached:
            self._frontier = reached
            return
        self.result.count += 1
        if len(self.result.departures) < self.keep:
            self.result.departures.append(Departure(self.env.tick, robot, what, before, after))
        # go on from the env's state, timers free
        self._frontier = {(*after, self.system.blank_timing(after))}

    def _reaches(self, start: Key, goal: Key, robot: int, kinds: frozenset[str]) -> set[Key]:
        """The model's states whose first five parts are ``goal``, reached from ``start`` by
        steps of these kinds (breadth first, over at most 256 states)."""
        seen = {start}
        queue = deque([start])
        found: set[Key] = set()
        while queue and len(seen) <= 256:
            key = queue.popleft()
            for op in self.system.enabled(key):
                if op[2][0] not in kinds or (robot >= 0 and op[1] != robot):
                    continue
                for t in self.system.run(key, op):
                    if t.key in seen:
                        continue
                    seen.add(t.key)
                    if t.key[:5] == goal:
                        found.add(t.key)
                    else:
                        queue.append(t.key)
        return found

    # -- the hooks ------------------------------------------------------------------------
    def _world(self) -> Key:
        """The state now, after checking what changed since the last engine call as a step
        of the world."""
        now = self.key()
        if self._last is not None:
            self._check(-1, "world", WORLD_OPS, self._last, now)
        self._last = now
        return now

    def _wrap_tick(self, deliver: Callable[[int], list[list[Message]]]) -> Callable[..., Any]:
        @functools.wraps(deliver)
        def tick(now: int) -> list[list[Message]]:
            self._done_inbox = set(range(self._n))
            if self._timed is not None and self._ticked:
                self._pass_tick(self._timed)
            self._ticked = True
            self._world()
            inboxes = deliver(now)
            self._inboxes = inboxes  # the same messages, now due: the abstract state is equal
            self._done_inbox = set()
            return inboxes

        return tick

    def _pass_tick(self, system: TimedSystem) -> None:
        """The model's tick between two of the env's: every path that matches so far must
        allow it (nothing due is left undone: each message delivered at its latency, each
        condition that surely holds raised). The world's steps of the tick that ended (the
        env's physics comes after its robots' steps) are checked after it."""
        self.result.checked["tick"] = self.result.checked.get("tick", 0) + 1
        ticked = {k for k in (system.after_tick(key) for key in self._frontier) if k is not None}
        if ticked:
            self._frontier = ticked
            return
        now = self._last if self._last is not None else self.key()
        self.result.count += 1
        if len(self.result.departures) < self.keep:
            self.result.departures.append(Departure(self.env.tick, -1, "tick", now, now))
        self._frontier = {(*now, system.blank_timing(now))}

    def _wrap_deliver(self, deliver_steps: Callable[..., Steps]) -> Callable[..., Steps]:
        @functools.wraps(deliver_steps)
        def steps(agent: Agent, messages: Iterable[Message]) -> Steps:
            before = self._world()
            result = yield from deliver_steps(agent, messages)
            self._done_inbox.add(agent.robot)
            after = self._last = self.key()
            self._check(agent.robot, "messages", ROBOT_OPS | {"msg"}, before, after)
            return result

        return steps

    def _wrap_raise(self, raise_steps: Callable[..., Steps]) -> Callable[..., Steps]:
        @functools.wraps(raise_steps)
        def steps(agent: Agent, event: Event, job: Any = None) -> Steps:
            self._done_inbox.add(agent.robot)
            before = self._world()
            result = yield from raise_steps(agent, event, job)
            after = self._last = self.key()
            if job is None:
                self._check(agent.robot, f"C-{event.name}", ROBOT_OPS | {"cond"}, before, after)
            else:
                what = f"sensed o{job.object_id}"
                self._check(agent.robot, what, ROBOT_OPS | {"sense"}, before, after)
            return result

        return steps

    def finish(self) -> Conformance:
        """Check the world's last step (after the last engine call) and return the result."""
        self._done_inbox = set(range(self._n))
        self._world()
        return self.result


def _subarea(rects: Any, x: float, y: float) -> int:
    for i, (x0, y0, x1, y1) in enumerate(np.asarray(rects).tolist()):
        if x0 <= x <= x1 and y0 <= y <= y1:
            return i
    raise ValueError(f"point ({x}, {y}) lies in no subarea")


def _key(m: Message, to: int) -> MsgKey:
    """The model's key of ``m`` as received by ``to`` (a broadcast is one message per
    receiver)."""
    return (m.kind, m.sender, to, job_key(m.job), m.slot)


def play(env: OSTParallelEnv, seed: int, system: System | None = None) -> Conformance:
    """One scripted episode of ``env`` from ``reset(seed=seed)``, checked by :class:`ModelTrace`
    (against ``system``, by default the script's model with approach failures)."""
    env.reset(seed=seed)
    trace = ModelTrace(env, system=system)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    return trace.finish()


__all__ = ["Conformance", "Departure", "ModelTrace", "play"]
