"""Scenes and controllers shared by the ost-bench tests (imported by spawned workers too)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from baselines.controllers import Policy, RandomController
from baselines.runner import Scene

TINY = {"n_robots": 2, "n_objects": 2, "n_max": 2, "area_width": 8.0, "area_height": 8.0}


def tiny(name: str = "tiny", max_cycles: int = 300, **more: Any) -> Scene:
    return Scene(name, {**TINY, "max_cycles": max_cycles, **more}, "tiny")


CROWDED = Scene(
    "crowded",
    {
        "n_robots": 2,
        "n_objects": 10,
        "n_max": 2,
        "area_width": 8.0,
        "area_height": 8.0,
        "max_cycles": 50,
    },
    "crowded",
)
"""Seed 4 of this scene cannot be generated (reset raises ValueError); seeds 3 and 5 can."""


@dataclass(frozen=True)
class DiesOn(RandomController):
    """A random controller whose worker process exits hard on one seed (a native crash)."""

    seed: int = 0

    @property
    def name(self) -> str:
        return "dies"

    def policy(self, seed: int) -> Policy | None:
        inner = super().policy(seed)
        assert inner is not None

        def act(env: Any, observations: Any) -> dict[str, Any]:
            if seed == self.seed:
                os._exit(3)
            return inner(env, observations)

        return act
