"""The motion module: navigation and object handling for each state's behaviour, and the
conditions it raises (arrivals, group complete, delivered)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.navigation import approach_point, navigate
from ost_env.modules.approach import Approach
from ost_env.modules.behaviour import COMMITTED, Behaviour
from ost_env.modules.search import REACHED, SearchModule
from ost_env.modules.yielding import make_way
from ost_env.world.physics import DELIVERED, World
from protocols.agent import Agent
from protocols.model import State


class MotionModule:
    """Turns every robot's behaviour into a desired velocity, and grasps when it can."""

    def __init__(self, world: World, search: SearchModule) -> None:
        self.world = world
        self.search = search
        n = world.n_robots
        self.intent = np.full(n, -1, dtype=np.int64)  # object a grasp command asked for
        self.goals = np.zeros((n, 2), dtype=np.float64)
        self.goal_objects = np.full(n, -1, dtype=np.intp)
        self.active = np.zeros(n, dtype=bool)
        self._places: dict[int, tuple[int, int, tuple[float, float]]] = {}
        self._ready: dict[int, bool] = {}
        self._by_object: dict[int, list[int]] = {}
        self._agents: Sequence[Agent] = ()
        self._behaviour_of: Mapping[State, Behaviour] = {}
        self._reached = [-1] * n  # per robot: the object it has been at since committing to it
        self.approach = Approach(world)  # places of groups (n >= 2), re-chosen without headway

    # -- behaviour -------------------------------------------------------------------------
    def grasp(self, agents: Sequence[Agent], behaviours: Sequence[Behaviour]) -> None:
        """Object handling, its own phase before planning: every CARRYING robot that holds
        nothing grasps the object its grasp command named once it is close enough."""
        carry = Behaviour.CARRY
        held = self.world.robot_holding
        for robot, behaviour in enumerate(behaviours):
            if behaviour is carry and held.item(robot) < 0 and agents[robot].memory.job:
                self._grasp_intended(robot)

    def plan(self, agents: Sequence[Agent], behaviours: Sequence[Behaviour]) -> NDArray[np.float64]:
        """Desired velocities for this tick (zero for robots that stand or hold an object)."""
        world, search = self.world, self.search
        goals, goal_objects, active = self.goals, self.goal_objects, self.active
        goal_objects.fill(-1)
        active.fill(True)
        held = world.robot_holding.tolist()
        sweep, resume, home, carry = (
            Behaviour.SWEEP,
            Behaviour.TO_RESUME,
            Behaviour.TO_HOME,
            Behaviour.CARRY,
        )
        for robot, behaviour in enumerate(behaviours):
            if behaviour is sweep:
                goals[robot] = search.goal[robot]
            elif behaviour is resume:
                goals[robot] = search.resume[robot]
            elif behaviour is home:
                goals[robot] = search.home[robot]
            elif behaviour in COMMITTED and (job := agents[robot].memory.job) is not None:
                if behaviour is carry and held[robot] >= 0:
                    active[robot] = False
                    continue
                slot = agents[robot].memory.slot
                goals[robot] = self._place(robot, job.object_id, slot, job.n_required)
                goal_objects[robot] = job.object_id
            else:
                active[robot] = False
        return navigate(
            world.robot_positions,
            make_way(world, goals, active, goal_objects),
            active,
            world.params,
            object_positions=world.object_positions,
            object_radii=world.object_radii,
            object_mask=world.object_status != DELIVERED,
            goal_objects=goal_objects,
        )

    def _grasp_intended(self, robot: int) -> bool:
        """Grasp the robot's intended object if it can (it holds nothing); whether it did."""
        world = self.world
        obj = int(self.intent[robot])
        if obj >= 0 and world.can_grasp(robot, obj):
            world.grasp(robot, obj)
            return True
        return False

    def _place(self, robot: int, obj: int, slot: int, n_slots: int) -> tuple[float, float]:
        if n_slots >= 2:  # a group's places are chosen by what is reachable (approach.py)
            return self.approach.goal(robot, obj, n_slots)
        cached = self._places.get(robot)
        if cached is not None and cached[0] == obj and cached[1] == slot:
            return cached[2]
        world = self.world
        point = approach_point(
            world.robot_positions[robot],
            world.object_positions[obj],
            float(world.object_radii[obj]),
            world.params.robot_radius,
            min(slot, n_slots - 1),
            n_slots,
        )
        self._places[robot] = (obj, slot, point)
        return point

    def forget(self, robot: int) -> None:
        self.intent[robot] = -1
        self._places.pop(robot, None)
        self.approach.release(robot)

    # -- conditions ------------------------------------------------------------------------
    def new_tick(self, agents: Sequence[Agent], behaviour_of: Mapping[State, Behaviour]) -> None:
        """Start a tick: index the robots by the object of their job (O(N) once per tick), and
        note which committed robots are at their job's object."""
        self._ready.clear()
        self._agents, self._behaviour_of = agents, behaviour_of
        by_object: dict[int, list[int]] = {}
        reached = self._reached
        for robot, agent in enumerate(agents):
            job = agent.memory.job
            if job is not None:
                by_object.setdefault(job.object_id, []).append(robot)
            obj = self._committed(robot)
            if obj < 0 or (reached[robot] != obj and not self._at_object(robot, obj)):
                reached[robot] = -1
            else:
                reached[robot] = obj
        self._by_object = by_object
        self.approach.prune(by_object)

    def job_reached(self, robot: int) -> bool:
        """Whether ``robot``, committed to its job's object (a to-job or carry behaviour), has
        been at it (able to grasp it, or holding it) at some tick since it committed to it. A
        robot pushed off the object after reaching it has still reached it; one not committed
        to an object has reached nothing."""
        obj = self._committed(robot)
        return obj >= 0 and (self._reached[robot] == obj or self._at_object(robot, obj))

    def waiting_at_job(self, robot: int) -> bool:
        """Whether ``robot`` has reached its job's object and waits there for its group: fewer
        than n_i of the robots committed to that object have reached it (:meth:`job_reached`;
        a member pushed off after reaching it still counts, as in the verifier's model, where
        the group is complete once n_i have arrived; carrying needs them there, see
        :meth:`group_ready`)."""
        obj = self._committed(robot)
        if obj < 0 or not self.job_reached(robot):
            return False
        count = sum(
            1
            for other in range(len(self._agents))
            if self._committed(other) == obj and self.job_reached(other)
        )
        return count < int(self.world.object_n[obj])

    def _committed(self, robot: int) -> int:
        """The object ``robot`` is committed to now, or -1."""
        if robot >= len(self._agents):
            return -1
        agent = self._agents[robot]
        job = agent.memory.job
        if job is None or self._behaviour_of[agent.state] not in COMMITTED:
            return -1
        return job.object_id

    def _at_object(self, robot: int, obj: int) -> bool:
        world = self.world
        return world.holding(robot) == obj or world.can_grasp(robot, obj)

    def state_changed(self) -> None:
        """A robot changed state: group verdicts of this tick must be recomputed."""
        self._ready.clear()

    def group_ready(
        self, obj: int, agents: Sequence[Agent], behaviour_of: Mapping[State, Behaviour]
    ) -> bool:
        """Whether n_i robots committed to ``obj`` are at it (able to grasp, or holding it).

        Only robots whose job was ``obj`` when the tick started are counted (each is checked
        again now): a robot that takes the job during the tick counts from the next one.
        """
        ready = self._ready.get(obj)
        if ready is None:
            world = self.world
            count = 0
            for robot in self._by_object.get(obj, ()):
                agent = agents[robot]
                job = agent.memory.job
                if (
                    job is None
                    or job.object_id != obj
                    or behaviour_of[agent.state] not in COMMITTED
                ):
                    continue
                if self._at_object(robot, obj):
                    count += 1
            ready = self._ready[obj] = count >= int(world.object_n[obj])
        return ready

    def at(self, robot: int, point: NDArray[np.float64]) -> bool:
        p = self.world.robot_positions[robot]
        return bool((p[0] - point[0]) ** 2 + (p[1] - point[1]) ** 2 <= REACHED * REACHED)

    def approach_failed(self, robot: int) -> bool:
        """C-approach-failed: the robot found no reachable place at its object (approach.py)."""
        return bool(self.approach.failed[robot])

    def delivered(self, agent: Agent) -> bool:
        job = agent.memory.job
        return job is not None and self.world.object_status[job.object_id] == DELIVERED
