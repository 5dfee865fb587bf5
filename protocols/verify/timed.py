"""The timed variant (``verify --timed``): small integer clocks in place of "any moment".

Time passes in ticks, as in the env. A ``tick`` step advances every clock by one; it may be
taken only when nothing is due, which makes these urgent, as the env's tick makes them:

- a message is delivered exactly ``latency`` ticks after it was sent (each message in flight
  carries its age; FIFO per (sender, receiver) pair as in the untimed model);
- a robot raises at most one condition per tick (the first that holds and fires, as the env
  does), and one that surely holds must be raised before time passes;
- a robot raises a condition or senses an object only once the messages due to it this tick
  are delivered, as in the env's tick (messages, then conditions, then sensing, per robot);
  robots still take their turns in any order;
- a timeout holds exactly when the robot's clock has reached it: ``wait-timeout`` at
  ``wait_timeout`` ticks, ``blocked-timeout`` at ``blocked_timeout``. A clock counts the ticks
  since the robot entered its state or last fired a timeout rule (the env's
  ``CooperationModule.elapsed``).

- a journey (to a job, home, the resume point) ends at any tick up to ``travel`` ticks after
  it began, and must end then: the env's wait timeout (1.5 x the time to cross the diagonal
  at carrying speed) exceeds every journey, so ``wait_timeout`` should exceed the help round
  (3 x latency) plus ``travel``, as the defaults do.

With ``any_timing`` (``verify --timed --any-timing``) the timeouts and journeys have no
length of their own: a timeout may expire at any tick once the robot's clock has reached the
round trip plus one, ``2 x latency + 1`` (the least the env accepts for either), and a journey
may end at any tick. Every run of the env with that latency, whatever its wait and blocked
timeouts and however long its journeys, is then a run of the model (each timing above is one
way of resolving these choices), so a verdict holds for all of them at once. A run in which
a timeout that may expire never does, or a journey never ends, is not fair (the timeout's
``cond`` class, the journey's ``arrive`` class is enabled and never taken), so ``progress``
does not count it.

Sweeps and transports stay nondeterministic (any tick: there is no geometry).

Clocks are kept small and exact: a clock is capped at the largest timeout (every comparison
``clock >= timeout`` is the same beyond it), and a robot in a state with no timeout rule has
clock 0 (it is reset when the robot enters another state before anything reads it).

The property checked in addition (``early-blocked``): no ``blocked`` broadcast while some
robot is in a state other than the ``calm`` ones, ``WAITING`` and ``BLOCKED`` by default, and is
not standing at a job it has joined whose group is incomplete (a state of behaviour
``to-job``, arrived, fewer than n_i committed robots there: a helper at an incomplete group
waits on its requester as the requester waits on helpers): a robot declares a deadlock only
when every robot is stuck.

A timed key is an untimed key plus ``(clocks, raised, ages, journeys)``: per robot its clock
and whether it raised a condition this tick, per channel of the untimed key the ages of its
messages, and per robot the ticks its journey has taken (0 when it is not on one).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from protocols.protocol_set import Script
from protocols.verify.model import TIMEOUTS, Key, Op, System, Transition, restarts_timer
from protocols.verify.step import R_ARRIVED, R_JOB, R_STATE
from protocols.verify.world import Scene

CALM = ("WAITING", "BLOCKED")
"""The states every robot must be in when a ``blocked`` broadcast is sent (by default), unless
it stands at a job it joined."""
LIMIT = 16  # the largest latency or timeout (ticks) accepted: clocks stay small
DEFAULTS = {"wait_timeout": 6, "blocked_timeout": 3, "travel": 2}
"""The lengths (ticks) of the exact timing when none is given."""


class TimedSystem(System):
    """:class:`System` with clocks: ``latency``, ``wait_timeout``, ``blocked_timeout`` and
    ``travel`` in ticks (each 1..16; None: 6, 3 and 2; the env requires blocked_timeout >
    2 x latency, the verifier does not, so that a setting that declares too early can be shown
    to); ``calm``: the states every robot must be in when ``blocked`` is broadcast, unless it
    stands at a job it joined (:meth:`stuck`). ``any_timing``: every timeout above the round
    trip and every journey length at once (see the module's text); the three lengths are then
    not given. ``relevance``, ``objects``: as for :class:`System`."""

    def __init__(
        self,
        script: Script,
        n_robots: int,
        approach_failures: bool = False,
        latency: int = 1,
        wait_timeout: int | None = None,
        blocked_timeout: int | None = None,
        travel: int | None = None,
        calm: tuple[str, ...] = CALM,
        any_timing: bool = False,
        relevance: bool = True,
        objects: bool | None = None,
    ) -> None:
        if not isinstance(any_timing, bool):
            raise ValueError(f"any_timing must be a bool, got {any_timing!r}")
        lengths = {
            "wait_timeout": wait_timeout,
            "blocked_timeout": blocked_timeout,
            "travel": travel,
        }
        given = {k: v for k, v in lengths.items() if v is not None}
        if any_timing and given:
            raise ValueError(
                f"any_timing covers every wait_timeout, blocked_timeout and travel at once; "
                f"give none of them (got {', '.join(given)})"
            )
        for name, value in {"latency": latency, **given}.items():
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= LIMIT:
                raise ValueError(f"{name} must be an int in 1..{LIMIT} (ticks), got {value!r}")
        super().__init__(script, n_robots, approach_failures, relevance=relevance, objects=objects)
        names = {st.name for st in self.protocol.states}
        unknown = sorted(set(calm) - names)
        if unknown or not calm:
            raise ValueError(
                f"calm must name states of {script.name} ({', '.join(sorted(names))}), "
                f"got {', '.join(calm) or 'none'}"
            )
        self.calm = frozenset(calm)
        self.latency = latency
        self.any_timing = any_timing
        self.least_timeout = 2 * latency + 1  # the least timeout the env accepts
        if any_timing:
            self.timeouts = {
                "wait-timeout": self.least_timeout,
                "blocked-timeout": self.least_timeout,
            }
            self.travel: int | None = None  # a journey may end at any tick
        else:
            length = {**DEFAULTS, **given}
            self.timeouts = {
                "wait-timeout": length["wait_timeout"],
                "blocked-timeout": length["blocked_timeout"],
            }
            self.travel = length["travel"]
        self.cap = max(self.timeouts.values())

    # -- states ------------------------------------------------------------------------------
    def initial_canonical(self, scene: Scene, ranks: tuple[int, ...]) -> Key:
        base = super().initial_canonical(scene, ranks)[:5]  # clocks stand for the barriers
        return (*base, self.blank_timing(base))

    def canonical_robots_with(self, key: Key) -> tuple[Key, tuple[int, ...]]:
        if len(key) == 5:
            return super().canonical_robots_with(key)
        # ranks are kept by every step, so only an initial state (all clocks 0, nothing in
        # flight) is ever renamed: its timing part is the same under any renaming
        base, p = super().canonical_robots_with(key[:5])
        if p != self._identity and (key[4] or any(key[5][0])):
            raise ValueError("a timed state is renamed only before anything happened")
        return (*base, key[5]), p

    # -- world facts ---------------------------------------------------------------------------
    def _holds(self, key: Key, infos: list[Any], r: int, name: str) -> bool | None:
        if name in TIMEOUTS:
            due = key[5][0][r] >= self.timeouts[name]
            # any timing: from the least timeout on, it may expire now or at a later tick
            return (None if due else False) if self.any_timing else due
        return super()._holds(key, infos, r, name)

    # -- transitions ---------------------------------------------------------------------------
    def enabled(self, key: Key) -> list[Op]:
        raised, ages = key[5][1], key[5][2]
        infos = self.infos(key)
        ops: list[Op] = [
            (("deliver", s, r), r, ("msg", s, r, q[0]))
            for (s, r, q), a in zip(key[4], ages, strict=True)
            if a[0] >= self.latency
        ]
        # the env's tick hands a robot the messages due to it before it raises a condition or
        # senses an object (OSTParallelEnv._run_modules): neither waits on a due delivery
        due = {op[1] for op in ops}
        for r in range(self.n):
            if not raised[r] and r not in due:
                ops += self.cond_ops(key, infos, r)
        return ops + [
            op for op in self.world_ops(key, infos) if op[2][0] != "sense" or op[1] not in due
        ]

    def successors(self, key: Key) -> Iterator[Transition]:
        urgent = False
        infos = self.infos(key)
        for op in self.enabled(key):
            ts = self.run(key, op)
            if ts and self._urgent(key, infos, op):
                urgent = True
            yield from ts
        if not urgent:
            yield self._tick(key)

    def after_tick(self, key: Key) -> Key | None:
        """``key`` one tick later, or None where something is due first (no tick there)."""
        infos = self.infos(key)
        for op in self.enabled(key):
            if self._urgent(key, infos, op) and self.run(key, op):
                return None
        return self._tick(key).key

    def _urgent(self, key: Key, infos: list[Any], op: Op) -> bool:
        """Whether ``op`` (which makes a step) must come before time passes: a due delivery,
        a condition that surely holds, the end of a journey that has lasted ``travel``."""
        kind = op[2][0]
        return (
            kind == "msg"
            or (kind == "cond" and self._holds(key, infos, op[1], op[2][2]) is True)
            or (kind == "arrive" and self.travel is not None and key[5][3][op[1]] >= self.travel)
        )

    def blank_timing(self, key: Key) -> Any:
        zeros = (0,) * self.n
        return (zeros, (False,) * self.n, tuple((0,) * len(q) for _, _, q in key[4]), zeros)

    def _tick(self, key: Key) -> Transition:
        clocks, _, ages, journeys = key[5]
        robots = key[2]
        new = tuple(
            min(c + 1, self.cap) if robots[r][R_STATE] in self.timed_states else 0
            for r, c in enumerate(clocks)
        )
        aged = tuple(tuple(a + 1 for a in q) for q in ages)
        travel = self.travel
        travelled = (
            journeys  # any timing: a journey's length is not counted (all zero)
            if travel is None
            else tuple(
                min(j + 1, travel) if self._travelling(robots[r]) else 0
                for r, j in enumerate(journeys)
            )
        )
        timing = (new, (False,) * self.n, aged, travelled)
        return Transition(("tick",), -1, ("tick",), (*key[:5], timing))

    def _travelling(self, rk: Any) -> bool:
        return not rk[R_ARRIVED] and self.stepper.dest(rk) is not None

    def run(self, key: Key, op: Op) -> list[Transition]:
        return [self._timed(key, op, t) for t in self.step(key, op)]

    def _timed(self, key: Key, op: Op, t: Transition) -> Transition:
        """``t``, a step of the untimed system from ``key``'s untimed part, with its clocks."""
        clocks, raised, ages, journeys = key[5]
        queues = {(s, r): list(a) for (s, r, _), a in zip(key[4], ages, strict=True)}
        what = op[2]
        if what[0] == "msg":
            queues[(what[1], what[2])].pop(0)
        for m in t.sent:
            queues.setdefault((m[1], m[2]), []).append(0)
        new_ages = tuple(tuple(queues[(s, r)]) for s, r, _ in t.key[4])
        robot = op[1]
        new_clocks, new_raised, new_journeys = clocks, raised, journeys
        if robot >= 0:
            before, after = key[2][robot], t.key[2][robot]
            same = self._travelling(after) and self.stepper.dest(before) == self.stepper.dest(after)
            j = journeys[robot] if same else 0
            new_journeys = (*journeys[:robot], j, *journeys[robot + 1 :])
            reset = any(restarts_timer(f) for f in t.firings)
            state = t.key[2][robot][R_STATE]
            c = 0 if reset or state not in self.timed_states else clocks[robot]
            new_clocks = (*clocks[:robot], c, *clocks[robot + 1 :])
            if what[0] == "cond":
                new_raised = (*raised[:robot], True, *raised[robot + 1 :])
        t.key = (*t.key, (new_clocks, new_raised, new_ages, new_journeys))
        if any(m[0] == "blocked" for m in t.sent):
            others = [r for r in range(self.n) if not self.stuck(key, r)]
            if others:
                r = others[0]
                rk = key[2][r]
                where = " (on its way)" if self._travelling(rk) else ""
                if not where and self.behaviour[rk[R_STATE]] == "to-job":
                    where = " (at a complete group)"
                t.flag = (
                    f"robot {robot} broadcast blocked while robot {r} is in {rk[R_STATE]}{where}"
                )
        return t

    def stuck(self, key: Key, r: int) -> bool:
        """Whether robot r of ``key`` counts as stuck for ``early-blocked``: in a calm state, or
        standing at the job it has joined while its group is incomplete (behaviour to-job,
        arrived, fewer than n_i committed robots there: a helper at an incomplete group waits
        on its requester as the requester waits on helpers; at a complete one it is about to
        carry)."""
        rk = key[2][r]
        if rk[R_STATE] in self.calm:
            return True
        if not rk[R_ARRIVED] or self.behaviour[rk[R_STATE]] != "to-job" or rk[R_JOB] is None:
            return False
        return not self.group_complete(key, self.infos(key), rk[R_JOB][0])
