"""Regenerate docs/episode.png and docs/episode.gif: the default scenario, seed 0.

Run from anywhere: ``python docs/make_media.py [--tick 400] [--every 10] [--seed 0]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ost_env import ost_v0
from ost_env.gif import record_episode, save_frame

DOCS = Path(__file__).resolve().parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tick", type=int, default=400, help="tick of the still frame")
    parser.add_argument("--every", type=int, default=10, help="ticks between GIF frames")
    args = parser.parse_args()

    env = ost_v0.parallel_env(render_mode="rgb_array")
    env.reset(seed=args.seed)
    while env.agents and env.tick < args.tick:
        env.step({a: 0 for a in env.agents})
    png = save_frame(env, DOCS / "episode.png")
    env.close()
    print(f"{png}: tick {env.tick}, {png.stat().st_size / 1024:.0f} KiB")

    gif = DOCS / "episode.gif"
    record = record_episode(ost_v0.parallel_env, gif, seed=args.seed, every=args.every)
    print(
        f"{gif}: {record['ticks']} ticks, delivered {record['delivered']}/{record['n_objects']}, "
        f"{gif.stat().st_size / 1024:.0f} KiB"
    )


if __name__ == "__main__":
    main()
