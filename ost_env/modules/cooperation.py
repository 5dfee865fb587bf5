"""The cooperation module's timers: C-wait-timeout and C-blocked-timeout.

A timeout fires when its limit has elapsed since the robot entered its state or since the
timeout last fired, whichever is later; so a timeout whose rule keeps the state (H16) fires again
each time the limit elapses. The module's R- events come from the channel (see the env).
"""

from __future__ import annotations

import numpy as np

from protocols.agent import Agent


class CooperationModule:
    def __init__(self, n_robots: int, wait_ticks: int, blocked_ticks: int) -> None:
        self.wait_ticks = wait_ticks
        self.blocked_ticks = blocked_ticks
        self.mark = np.full(n_robots, -1, dtype=np.int64)

    def elapsed(self, agent: Agent, tick: int) -> int:
        return tick - max(agent.entered_tick, int(self.mark[agent.robot]))

    def fired(self, robot: int, tick: int) -> None:
        self.mark[robot] = tick
