"""Checks of the arguments of ``reset()``, in the env's words, before anything changes.

``seed`` is None (fresh entropy) or an int >= 0 (numpy ints too; not a bool, whose True would
silently mean seed 1). ``options`` is None or a mapping; no option is defined yet, so every key
is accepted and ignored (PettingZoo's API test passes ``{"options": 1}``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, cast

import numpy as np

__all__ = ["check_options", "check_seed", "episode_seed"]


def check_seed(seed: object) -> int | None:
    """The seed as a Python int (or None), or ValueError saying what a seed is."""
    if seed is None:
        return None
    if isinstance(seed, bool | np.bool_) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(
            f"reset(seed=...) must be None or an int >= 0 (numpy ints too), got {seed!r}"
        )
    return int(seed)


def episode_seed(seed: int | None) -> int:
    """The seed an episode runs on: ``seed`` itself, or for None a fresh one drawn from the
    OS's entropy (the 128 bits ``default_rng(None)`` would draw). Keeping the drawn seed lets a
    copy of the env, or a reader of its trace or episode file, replay an unseeded episode."""
    if seed is not None:
        return seed
    return cast(int, np.random.SeedSequence().entropy)  # drawn, so an int (typed wider)


def check_options(options: object) -> Mapping[str, Any] | None:
    """``options`` unchanged if it is None or a mapping, else TypeError."""
    if options is not None and not isinstance(options, Mapping):
        raise TypeError(
            f"reset(options=...) must be None or a dict (its keys are accepted and ignored: "
            f"the env defines no options), got {type(options).__name__} {options!r}"
        )
    return options
