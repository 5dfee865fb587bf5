"""Checks of the arguments of ``reset()``, in the env's words, before anything changes.

``seed`` is None or an int >= 0 (numpy ints too; not a bool, whose True would silently mean seed
1). As in Gymnasium, a seed restarts the env's stream of episode seeds and an unseeded reset
takes the next seed of the stream (fresh entropy only when nothing seeded it yet), so a client
that seeds once and then resets (SuperSuit, TorchRL, RLlib) replays the same episodes.
``options`` is None or a mapping; no option is defined yet, so every key is accepted and ignored
(PettingZoo's API test passes ``{"options": 1}``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

__all__ = ["SeedStream", "check_options", "check_seed", "episode_seed"]


def check_seed(seed: object) -> int | None:
    """The seed as a Python int (or None), or ValueError saying what a seed is."""
    if seed is None:
        return None
    if isinstance(seed, bool | np.bool_) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(
            f"reset(seed=...) must be None or an int >= 0 (numpy ints too), got {seed!r}"
        )
    return int(seed)


@dataclass(frozen=True)
class SeedStream:
    """Where an env's episode seeds come from: the last seed given to ``reset`` (or drawn from
    the OS's entropy) and how many unseeded episodes have run since."""

    root: int
    taken: int = 0

    def next(self) -> tuple[int, SeedStream]:
        """The seed of the next unseeded episode (a pure function of the stream) and the
        stream after it."""
        words = np.random.SeedSequence(self.root, spawn_key=(self.taken,)).generate_state(
            1, np.uint64
        )
        return int(words[0]), SeedStream(self.root, self.taken + 1)


def episode_seed(seed: int | None, stream: SeedStream | None) -> tuple[int, SeedStream]:
    """The seed an episode runs on and the env's stream after it: ``seed`` itself (which
    restarts the stream), or for None the stream's next seed, or with no stream yet a fresh
    seed drawn from the OS's entropy (the 128 bits ``default_rng(None)`` would draw). Keeping
    the seed lets a copy of the env, or a reader of its trace or episode file, replay the
    episode."""
    if seed is None and stream is not None:
        return stream.next()
    if seed is None:
        seed = cast(int, np.random.SeedSequence().entropy)  # drawn, so an int (typed wider)
    return seed, SeedStream(seed)


def check_options(options: object) -> Mapping[str, Any] | None:
    """``options`` unchanged if it is None or a mapping, else TypeError."""
    if options is not None and not isinstance(options, Mapping):
        raise TypeError(
            f"reset(options=...) must be None or a dict (its keys are accepted and ignored: "
            f"the env defines no options), got {type(options).__name__} {options!r}"
        )
    return options
