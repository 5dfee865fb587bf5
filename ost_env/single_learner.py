"""One robot learns one module, the others run the script: the OST as a Gymnasium env.

``gymnasium.make("ost/ObjectSortingModule-v0", module="cooperation", robot=0, **config)``.
The multi-agent env runs underneath with ``learned_modules={module: [robot]}``; every other
robot (and every other module of the learning robot) keeps the script's rules. In
``step_mode="decision"`` (the default here) a step runs the scripted ticks until the learning
robot has a decision pending, so every step is a real decision of the policy.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from numpy.typing import NDArray

from ost_env.config import MODULES, OSTConfig
from ost_env.env import EPISODE_KEY, OSTParallelEnv

__all__ = ["EPISODE_KEY", "ObjectSortingModuleEnv"]


class ObjectSortingModuleEnv(gymnasium.Env[Any, Any]):
    """The learning robot's view of the OST: its observation, action space, mask and the team
    reward. ``terminated`` when every object is delivered, ``truncated`` at ``max_cycles``."""

    # gymnasium.make reads the class's render modes; Env declares metadata a plain attribute
    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": ["human", "rgb_array"],
        "render_fps": OSTParallelEnv.metadata["render_fps"],
    }

    def __init__(
        self,
        module: str = "cooperation",
        robot: int = 0,
        step_mode: str = "decision",
        render_mode: str | None = None,
        **config: Any,
    ) -> None:
        if not isinstance(module, str) or module not in MODULES:
            raise ValueError(f"module must be one of {', '.join(MODULES)}, got {module!r}")
        if "learned_modules" in config:
            raise ValueError(
                "learned_modules is set by the single-learner env from module= and robot=; "
                "for other bindings use ost_v0.parallel_env(learned_modules=...)"
            )
        # validates every other keyword (unknown keys, ranges) before the robot is checked
        n_robots = OSTConfig.from_dict(config).n_robots
        if not isinstance(robot, int) or isinstance(robot, bool) or not 0 <= robot < n_robots:
            raise ValueError(f"robot must be an int in 0..{n_robots - 1}, got {robot!r}")
        self.module = module
        self.robot = robot
        self.env = OSTParallelEnv(
            learned_modules={module: [robot]},
            step_mode=step_mode,
            render_mode=render_mode,
            **config,
        )
        self.agent = self.env.possible_agents[robot]
        self.render_mode = render_mode
        self.observation_space = self.env.observation_space(self.agent)
        self.action_space = self.env.action_space(self.agent)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        # A seed is the multi-agent env's seed (so episode s here is episode s of ost_v0); an
        # unseeded reset draws the next one from the env's generator, which a seed restarts.
        inner = seed if seed is not None else int(self.np_random.integers(0, 2**62))
        observations, infos = self.env.reset(seed=inner, options=options)
        return observations[self.agent], infos[self.agent]

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        env = self.env
        actions = {a: env.scripted_action(a) for a in env.agents}  # the others' no-ops
        actions[self.agent] = action
        observations, rewards, terminations, truncations, infos = env.step(actions)
        info = infos[self.agent]
        return (
            observations[self.agent],
            float(rewards[self.agent]),
            bool(terminations[self.agent]),
            bool(truncations[self.agent]),
            info,
        )

    def episode_record(self) -> dict[str, Any]:
        """The episode so far (see ``OSTParallelEnv.episode_record``)."""
        return self.env.episode_record()

    def action_masks(self) -> NDArray[np.bool_]:
        """The learning robot's discrete actions open now, for sb3-contrib's MaskablePPO."""
        return self.env.action_mask(self.agent).astype(bool)

    def render(self) -> NDArray[np.uint8] | None:
        return self.env.render()

    def close(self) -> None:
        self.env.close()
