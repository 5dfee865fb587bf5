"""Controllers the evaluation runner plays: what drives the robots of one episode.

A controller is a frozen, picklable spec (it travels to worker processes and Ray workers). It
says which env settings it needs (the script, the learned modules) and makes, per episode, a
:data:`Policy` that answers the learned decisions pending in a step. Kinds:

- :class:`ScriptController`: a shipped script (``hcp``) or a ``.ost`` file; every module
  scripted, the policy is never asked.
- :class:`RandomController` (``random``): the cooperation module's decisions (offer help,
  select partners, resolve a deadlock) chosen uniformly among the masked actions, seeded by the
  episode seed: the floor a learned cooperation module must beat.
- :class:`GreedyController` (``greedy``): a centralised controller with privileged world
  knowledge: it knows every object from the start and sends each robot's search, through the
  decision channel, straight to the nearest unclaimed object of its own subarea before it sweeps
  the rest. Cooperation stays the script's. It is an upper reference for how much of the
  completion time is spent finding objects, not an optimal planner.
- :class:`CheckpointController` (a ``.zip`` path): a policy trained by ``python -m train``,
  loaded after checking the sha256 beside it (see :mod:`baselines.checkpoint`).

:func:`parse_controller` turns the command line's strings into these.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ost_env.world.physics import AT_ORIGIN

SHIPPED_SCRIPTS = ("hcp", "hcp-no-deadlock-handling", "hcp-literal")

Policy = Callable[[Any, Mapping[str, Any]], dict[str, Any]]
"""``policy(env, observations) -> actions``: called only when ``env.pending()`` is not empty;
returns an action for every agent in ``env.agents`` (0 for those with nothing pending)."""


class Controller(Protocol):
    """What the runner needs of a controller."""

    @property
    def name(self) -> str:
        """A stable identifier: record keys and file names are built from it."""
        ...

    def env_overrides(self, scene: Mapping[str, Any]) -> dict[str, Any]:
        """The env settings this controller needs on top of the scene's (script, learned
        modules); the scene may not set these itself."""
        ...

    def policy(self, seed: int) -> Policy | None:
        """The policy for one episode on ``seed`` (None: every module is scripted)."""
        ...


@dataclass(frozen=True)
class ScriptController:
    script: str
    """A shipped script name or a path to a ``.ost`` file."""

    @property
    def name(self) -> str:
        return self.script if self.script in SHIPPED_SCRIPTS else f"file-{Path(self.script).stem}"

    def env_overrides(self, scene: Mapping[str, Any]) -> dict[str, Any]:
        return {"script": self.script}

    def policy(self, seed: int) -> Policy | None:
        return None


def _options_for(scene: Mapping[str, Any]) -> int:
    """K for a learned cooperation module: the default 4, or n_max - 1 when that is larger."""
    n_max = int(scene.get("n_max") or 3)
    return max(4, min(8, n_max - 1))


@dataclass(frozen=True)
class RandomController:
    module: str = "cooperation"
    """The module whose decisions are random: cooperation or search (uniform among the masked
    actions) or motion (a uniform velocity command in [-1, 1]^2)."""
    script: str = "hcp"
    """The script that runs every other module."""
    decision_options: int | None = None
    """K for a random cooperation module (None: 4, or n_max - 1 when that is larger)."""
    robots: tuple[int, ...] | None = None
    """The robots whose module is random (None: every robot)."""

    def __post_init__(self) -> None:
        if self.module not in ("cooperation", "search", "motion"):
            raise ValueError(
                f"a random controller's module must be cooperation, search or motion, got "
                f"{self.module!r}"
            )

    @property
    def name(self) -> str:
        name = "random" if self.module == "cooperation" else f"random-{self.module}"
        if self.script != "hcp":
            name += f"-{Path(self.script).stem}"
        if self.decision_options is not None:
            name += f"-k{self.decision_options}"
        if self.robots is not None:
            name += "-r" + "_".join(str(r) for r in self.robots)
        return name

    def env_overrides(self, scene: Mapping[str, Any]) -> dict[str, Any]:
        robots = None if self.robots is None else list(self.robots)
        k = self.decision_options if self.decision_options is not None else _options_for(scene)
        return {
            "script": self.script,
            "learned_modules": (self.module,) if robots is None else {self.module: robots},
            "decision_options": k,
        }

    def policy(self, seed: int) -> Policy | None:
        # its own stream, apart from the env's: the scene is the same as every other controller's
        rng = np.random.default_rng([seed, 0x5EED])
        motion = self.module == "motion"

        def act(env: Any, observations: Mapping[str, Any]) -> dict[str, Any]:
            pending = env.pending()
            out: dict[str, Any] = {}
            for agent in env.agents:
                if agent not in pending:
                    out[agent] = np.zeros(2) if motion else 0
                elif motion:
                    out[agent] = rng.uniform(-1.0, 1.0, 2)
                else:
                    out[agent] = int(rng.choice(np.flatnonzero(env.action_mask(agent))))
            return out

        return act


@dataclass(frozen=True)
class GreedyController:
    script: str = "hcp"

    @property
    def name(self) -> str:
        return "greedy" if self.script == "hcp" else f"greedy-{Path(self.script).stem}"

    def env_overrides(self, scene: Mapping[str, Any]) -> dict[str, Any]:
        return {"script": self.script, "learned_modules": ("search",)}

    def policy(self, seed: int) -> Policy | None:
        return _greedy_search


def _greedy_search(env: Any, observations: Mapping[str, Any]) -> dict[str, Any]:
    """Each pending search decision: the open cell nearest the nearest object still at its
    origin, unclaimed, in the robot's own subarea; with none left, the nearest open cell."""
    world = env.world
    status = world.object_status
    positions = world.object_positions
    claimed = env.claimed()  # privileged: every robot's commitment, read centrally
    start = env.decisions.actions.search_start
    out: dict[str, Any] = {a: 0 for a in env.agents}
    for agent, point in env.pending().items():
        robot = point.robot
        x0, y0, x1, y1 = env.rects[robot].tolist()
        rx, ry = world.robot_positions[robot].tolist()
        target: tuple[float, float] = (rx, ry)
        best = math.inf
        for obj in range(world.n_objects):
            if status[obj] != AT_ORIGIN or obj in claimed:
                continue
            ox, oy = positions[obj].tolist()
            if not (x0 <= ox < x1 and y0 <= oy < y1):
                continue
            d = math.dist((rx, ry), (ox, oy))
            if d < best:
                best, target = d, (ox, oy)
        cell = min(point.options, key=lambda p: (math.dist(p.location, target), p.index))
        out[agent] = start + cell.index
    return out


@dataclass(frozen=True)
class CheckpointController:
    path: str
    """A run's ``model.zip`` written by ``python -m train`` (``model.zip.sha256`` and
    ``run.json`` beside it)."""

    @property
    def name(self) -> str:
        p = Path(self.path)
        return f"ckpt-{p.parent.name}-{p.stem}" if p.parent.name else f"ckpt-{p.stem}"

    def env_overrides(self, scene: Mapping[str, Any]) -> dict[str, Any]:
        from baselines.checkpoint import checkpoint_info

        info = checkpoint_info(self.path)
        return {
            "script": info.script,
            "learned_modules": {m: list(rs) for m, rs in info.learned},
            "decision_options": info.decision_options,
        }

    def policy(self, seed: int) -> Policy | None:
        from baselines.checkpoint import load_policy

        return load_policy(self.path)


def parse_controller(text: str) -> Controller:
    """A controller from its command-line spelling: a shipped script name, ``random``,
    ``greedy``, a ``.ost`` file or a ``.zip`` checkpoint. ValueError names what is valid."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"a controller must be a non-empty string, got {text!r}")
    text = text.strip()
    if text in SHIPPED_SCRIPTS:
        return ScriptController(text)
    if text == "random":
        return RandomController()
    if text in ("random-search", "random-motion"):
        return RandomController(module=text.removeprefix("random-"))
    if text == "greedy":
        return GreedyController()
    if text.endswith(".ost"):
        if not Path(text).is_file():
            raise ValueError(f"controller {text!r}: no such script file")
        return ScriptController(text)
    if text.endswith(".zip"):
        from baselines.checkpoint import checkpoint_info

        checkpoint_info(text)  # a missing or incomplete checkpoint fails here, by name
        return CheckpointController(text)
    raise ValueError(
        f"unknown controller {text!r}; valid: {', '.join(SHIPPED_SCRIPTS)}, random, "
        "random-search, random-motion, greedy, a path to a .ost script or to a model.zip of "
        "a python -m train run"
    )


def parse_controllers(text: str) -> list[Controller]:
    """Comma-separated controllers, each once."""
    out = [parse_controller(part) for part in text.split(",")]
    names = [c.name for c in out]
    doubles = sorted({n for n in names if names.count(n) > 1})
    if doubles:
        raise ValueError(f"controllers named twice: {', '.join(doubles)}")
    return out
