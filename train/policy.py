"""A trained model as the env's policy: every learning robot's action in one batch."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from sb3_contrib import MaskablePPO
from stable_baselines3.common.base_class import BaseAlgorithm


def act(
    env: Any,
    observations: Mapping[str, Any],
    model: BaseAlgorithm,
    agents: Sequence[str] | None = None,
) -> dict[str, Any]:
    """The deterministic action of ``model`` for each of ``agents`` (default: every robot), as
    one batch in that order; MaskablePPO reads the env's masks."""
    names = list(env.possible_agents if agents is None else agents)
    first = observations[names[0]]
    if isinstance(first, dict):
        batch: Any = {k: np.stack([observations[a][k] for a in names]) for k in first}
    else:
        batch = np.stack([observations[a] for a in names])
    if isinstance(model, MaskablePPO):
        masks = np.stack([env.action_mask(a).astype(bool) for a in names])
        chosen, _ = model.predict(batch, action_masks=masks, deterministic=True)
    else:
        chosen, _ = model.predict(batch, deterministic=True)
    if isinstance(model.action_space, spaces.Discrete):
        return {a: int(chosen[j]) for j, a in enumerate(names)}
    return {a: np.asarray(chosen[j], dtype=np.float64) for j, a in enumerate(names)}
