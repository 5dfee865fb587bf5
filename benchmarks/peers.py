"""Peer environments, stepped with random actions, for the same-run comparison.

Each is optional (the ``bench`` extra). A peer counts as installed when its distribution is
(``importlib.metadata``): then it must import and step, and a failure is an error, never "not
installed". mpe2's simple_spread is taken at the newest version the installed mpe2 ships
(1.2 has ``simple_spread_v4``, earlier releases ``_v3``). Gymnasium peers are made without
Gymnasium's passive env checker, whose warnings about the peers' own reward types are not ours
to print (and whose wrapper would be timed too).
"""

from __future__ import annotations

import importlib
import pkgutil
import re
import time
from importlib import metadata
from typing import Any

import numpy as np

__all__ = ["PEERS", "PeerError", "installed", "peer_steps_per_second", "spread_module"]

PEERS = {
    "lbforaging 15x15 8p coop": ("gym", "lbforaging", "Foraging-15x15-8p-4f-coop-v3"),
    "rware large 8ag": ("gym", "rware", "rware-large-8ag-easy-v2"),
    "mpe2 simple_spread N=8": ("pz", "mpe2", "8"),
}
"""name -> (kind, distribution and top-level package, Gymnasium id or agent count)."""


class PeerError(RuntimeError):
    """An installed peer that cannot be imported or run."""


def installed(package: str) -> bool:
    """Whether the distribution ``package`` is installed."""
    try:
        metadata.distribution(package)
    except metadata.PackageNotFoundError:
        return False
    return True


def spread_module(package: Any) -> str:
    """The newest ``simple_spread_vN`` module the imported mpe2 ``package`` ships."""
    found = [
        (int(m[1]), m[0])
        for info in pkgutil.iter_modules(package.__path__)
        if (m := re.fullmatch(r"simple_spread_v(\d+)", info.name))
    ]
    if not found:
        raise PeerError(f"mpe2 {package.__version__} ships no simple_spread_vN module")
    return f"{package.__name__}.{max(found)[1]}"


def peer_steps_per_second(name: str, steps: int) -> float | None:
    """Random-action steps per second of peer ``name``; None if it is not installed; PeerError
    if it is installed but fails to import or run."""
    kind, package, spec = PEERS[name]
    if not installed(package):
        return None
    try:
        imported = importlib.import_module(package)
        if kind == "gym":
            return _gym_rate(spec, steps)
        return _pz_rate(importlib.import_module(spread_module(imported)), int(spec), steps)
    except PeerError:
        raise
    except Exception as exc:  # any failure of an installed peer is the benchmark's error
        raise PeerError(f"peer {name!r} is installed but failed: {exc!r}") from exc


def _gym_rate(spec: str, steps: int) -> float:
    import gymnasium

    rng = np.random.default_rng(0)
    env: Any = gymnasium.make(spec, disable_env_checker=True)
    env.reset(seed=0)
    space = env.action_space
    actions = [tuple(int(rng.integers(s.n)) for s in space) for _ in range(64)]
    start = time.perf_counter()
    for i in range(steps):
        _, _, terminated, truncated, _ = env.step(actions[i % 64])
        if terminated is True or truncated is True:
            env.reset(seed=i)
    return steps / (time.perf_counter() - start)


def _pz_rate(module: Any, n: int, steps: int) -> float:
    rng = np.random.default_rng(0)
    penv = module.parallel_env(N=n, max_cycles=10**9)
    penv.reset(seed=0)
    spaces = {a: penv.action_space(a) for a in penv.agents}
    actions = [{a: int(rng.integers(s.n)) for a, s in spaces.items()} for _ in range(64)]
    start = time.perf_counter()
    for i in range(steps):
        penv.step(actions[i % 64])
        if not penv.agents:
            penv.reset(seed=i)
    return steps / (time.perf_counter() - start)
