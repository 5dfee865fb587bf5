"""Env steps per second of the OST environment, every module scripted.

``python -m benchmarks.speed [--robots 4 8 16] [--steps 2000] [--repeats 3]`` plays the default
scenario (M = 2N objects at N != 4, the area growing with N to keep the density) with no-op
actions, resetting when an episode ends, and prints env steps/s and robot-steps/s, the best of
interleaved repeats. Figures move 30-40 % with machine load: compare rows of one run only.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from typing import Any

from ost_env import ost_v0


def scenario(n_robots: int) -> dict[str, Any]:
    """The default scenario at N = 4; otherwise M = 2N with the area scaled to keep density."""
    if n_robots == 4:
        return {}
    side = 20.0 * math.sqrt(n_robots / 4)
    return {
        "n_robots": n_robots,
        "n_objects": 2 * n_robots,
        "area_width": side,
        "area_height": side,
    }


def steps_per_second(config: dict[str, Any], steps: int, seed: int = 0) -> float:
    env = ost_v0.parallel_env(**config)
    env.reset(seed=seed)
    noop = {a: 0 for a in env.possible_agents}
    start = time.perf_counter()
    for _ in range(steps):
        if not env.agents:
            seed += 1
            env.reset(seed=seed)
        env.step(noop)
    return steps / (time.perf_counter() - start)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed", description=__doc__)
    parser.add_argument("--robots", type=int, nargs="+", default=[4, 8])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    best: dict[int, float] = {}
    for _ in range(args.repeats):  # interleaved: every size once per round
        for n in args.robots:
            best[n] = max(best.get(n, 0.0), steps_per_second(scenario(n), args.steps))
    print(f"{'N':>5} {'env steps/s':>12} {'robot-steps/s':>14}")
    for n in args.robots:
        print(f"{n:>5} {best[n]:>12,.0f} {best[n] * n:>14,.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
