"""Peer environments, stepped with random actions, for the same-run comparison.

Each is optional (the ``bench`` extra): a peer that is not installed reports 0.
"""

from __future__ import annotations

import importlib
import time
from typing import Any

import numpy as np

PEERS = {
    "lbforaging 15x15 8p coop": ("gym", "lbforaging", "Foraging-15x15-8p-4f-coop-v3"),
    "rware large 8ag": ("gym", "rware", "rware-large-8ag-easy-v2"),
    "mpe2 simple_spread N=8": ("pz", "mpe2.simple_spread_v3", "8"),
}


def peer_steps_per_second(name: str, steps: int) -> float:
    kind, module, spec = PEERS[name]
    try:
        imported = importlib.import_module(module)
    except ImportError:
        return 0.0
    rng = np.random.default_rng(0)
    if kind == "gym":
        import gymnasium

        env: Any = gymnasium.make(spec)
        env.reset(seed=0)
        space = env.action_space
        actions = [tuple(int(rng.integers(s.n)) for s in space) for _ in range(64)]
        start = time.perf_counter()
        for i in range(steps):
            _, _, terminated, truncated, _ = env.step(actions[i % 64])
            if terminated is True or truncated is True:
                env.reset(seed=i)
        return steps / (time.perf_counter() - start)
    penv = imported.parallel_env(N=int(spec), max_cycles=10**9)
    penv.reset(seed=0)
    spaces = {a: penv.action_space(a) for a in penv.agents}
    actions = [{a: int(rng.integers(s.n)) for a, s in spaces.items()} for _ in range(64)]
    start = time.perf_counter()
    for i in range(steps):
        penv.step(actions[i % 64])
        if not penv.agents:
            penv.reset(seed=i)
    return steps / (time.perf_counter() - start)
