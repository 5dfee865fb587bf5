"""The :class:`protocols.host.Host` of the OST world: clock, positions, radio and hands."""

from __future__ import annotations

from collections.abc import Callable

from ost_env.channel import Channel
from ost_env.modules.motion import MotionModule
from ost_env.modules.search import SearchModule
from ost_env.world.physics import World
from protocols.messages import Job


class Services:
    """What the rule engine's actions use. ``grasp`` records the intent; the motion module
    grasps once the robot is at its place around the object."""

    def __init__(
        self,
        world: World,
        channel: Channel,
        motion: MotionModule,
        search: SearchModule,
        clock: Callable[[], int],
    ) -> None:
        self.world = world
        self.channel = channel
        self.motion = motion
        self.search = search
        self._clock = clock

    @property
    def tick(self) -> int:
        return self._clock()

    def position(self, robot: int) -> tuple[float, float]:
        p = self.world.robot_positions[robot]
        return (float(p[0]), float(p[1]))

    def send(
        self, sender: int, receiver: int, kind: str, job: Job | None = None, slot: int = 0
    ) -> None:
        self.channel.send(sender, receiver, kind, self._clock(), self.position(sender), job, slot)

    def grasp(self, robot: int, job: Job) -> None:
        self.motion.intent[robot] = job.object_id

    def release(self, robot: int) -> None:
        self.world.release(robot)
        self.motion.forget(robot)

    def subarea_unfinished(self, robot: int) -> bool:
        return not self.search.finished(robot)

    def waiting_at_job(self, robot: int) -> bool:
        return self.motion.waiting_at_job(robot)
