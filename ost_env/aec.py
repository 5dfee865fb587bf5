"""The AEC form of the env: PettingZoo's parallel-to-AEC conversion, checked at every call.

PettingZoo's conversion buffers each agent's action and hands them to the parallel ``step`` once
the last agent has acted, so an illegal action was found only there: after it had been stored,
and every later step failed on it until ``reset()``. Here each agent's action is checked at that
agent's own ``step`` (the parallel env's own check), and a rejected call raises and stores
nothing: the same agent is still to act. A step before ``reset()``, after ``close()`` or after
the episode ended (every done agent has taken its ``None`` step) raises RuntimeError; a done
agent's step must pass ``None``.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.conversions import parallel_to_aec_wrapper
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from ost_env.env import OSTParallelEnv

__all__ = ["OSTAECEnv", "OSTOrderEnforcingWrapper"]


class OSTAECEnv(parallel_to_aec_wrapper):
    """``parallel_to_aec`` of an :class:`OSTParallelEnv`, with each action checked on arrival."""

    def __init__(self, parallel_env: OSTParallelEnv) -> None:
        super().__init__(parallel_env)
        self._has_reset = False

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        super().reset(seed=seed, options=options)  # raises before changing anything
        self._has_reset = True

    def step(self, action: Any) -> None:
        env: OSTParallelEnv = self.env
        if env.closed:
            raise RuntimeError("the env is closed; call reset() to reopen it before step()")
        if not self._has_reset:
            raise RuntimeError("call reset() before step()")
        if not self.agents:
            raise RuntimeError("the episode has ended; call reset() before step()")
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            if action is not None:
                raise ValueError(
                    f"{agent} is done (terminated or truncated): its step takes None, "
                    f"got {action!r}"
                )
        else:
            env.check_action(agent, action)
        super().step(action)


class OSTOrderEnforcingWrapper(OrderEnforcingWrapper):
    """PettingZoo's order checks, with a step after the episode's end an error, not a warning,
    and a step before reset() a RuntimeError like the parallel env's (not an AssertionError).

    PettingZoo's wrapper marks itself reset before it calls ``reset()``, so a rejected reset
    (a bad seed) left it "reset" with no agents to read; here the mark follows success.
    """

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> None:
        self.env.reset(seed=seed, options=options)  # raises before anything changes
        self._has_reset = True
        self._has_updated = True

    def step(self, action: Any) -> None:
        if not self._has_reset:
            raise RuntimeError("call reset() before step()")
        if not self.agents:
            raise RuntimeError("the episode has ended; call reset() before step()")
        super().step(action)
