"""Named suites: blocks of scenes, each with the controllers and seeds it is played with.

``standard`` (the default of ``ost-bench run``: 1,420 episodes, 1,020 of them hcp) is sized to
run in one to two hours on a 2-core machine shared with other work, and still answer the
questions the report asks:

- ``pair``: N = 2, 4 objects, n_max = 2 in 8 m x 8 m, the smallest deadlock (two robots that
  each find an object needing two); hcp on 700 seeds, hcp-no-deadlock-handling on the first 200;
- ``dense-3`` (N = 3, 12 objects, n_max = 3, 10 m x 10 m) and ``dense-4`` (N = 4, 16 objects,
  n_max = 4, 12 m x 12 m): dense scenes where every robot can be committed at once, measured to
  deadlock in about a third of the episodes without handling; hcp, hcp-no-deadlock-handling and
  hcp-literal, 30 seeds;
- ``robots``: N = 2, 3, 4, 6 with 8 objects, n_max = 2 in 12 m x 12 m (completion and waiting
  time vs N, speed-up); hcp, 30 seeds;
- ``objects``: M = 2, 4, 8, 12 with N = 3, n_max = 2 in 12 m x 12 m (completion time vs M);
  hcp, 30 seeds;
- ``controllers``: the default scene in 16 m x 16 m, every controller kind (random and greedy
  included), 20 seeds.

``smoke`` is the same shape with a handful of short episodes, for trying the tool out.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from baselines.controllers import Controller, parse_controllers
from baselines.runner import Scene, Task


@dataclass(frozen=True)
class Block:
    """Scenes played with the same controllers on the same seeds."""

    scenes: tuple[Scene, ...]
    controllers: tuple[Controller, ...]
    seeds: tuple[int, ...]


def order_tasks(blocks: Sequence[Block]) -> list[Task]:
    """Every task of the blocks, seed-major: a sweep stopped early holds a few seeds of every
    family rather than every seed of a few. Each key once (a later block's duplicate dropped)."""
    out: list[Task] = []
    seen: set[tuple[str, str, int]] = set()
    names = [s.name for b in blocks for s in b.scenes]
    configs = {s.name: s for b in blocks for s in b.scenes}
    if len(configs) != len(set(names)) or any(
        configs[s.name] != s for b in blocks for s in b.scenes
    ):
        raise ValueError("a scene name is used for two different scenes")
    top = max((max(b.seeds, default=-1) for b in blocks), default=-1)
    wanted = {seed for b in blocks for seed in b.seeds}
    for seed in range(top + 1):
        if seed not in wanted:
            continue
        for block in blocks:
            if seed not in block.seeds:
                continue
            for scene in block.scenes:
                for controller in block.controllers:
                    task = Task(scene, controller, seed)
                    if task.key not in seen:
                        seen.add(task.key)
                        out.append(task)
    return out


def _scene(name: str, family: str, **config: object) -> Scene:
    return Scene(name, config, family)


def standard(scale: float = 1.0) -> list[Block]:
    """The standard suite; ``scale`` multiplies every block's number of seeds (smoke: small)."""

    def seeds(n: int) -> tuple[int, ...]:
        return tuple(range(max(1, round(n * scale))))

    def area(side: float) -> dict[str, float]:
        return {"area_width": side, "area_height": side}

    scripts = parse_controllers("hcp,hcp-no-deadlock-handling")
    dense_controllers = parse_controllers("hcp,hcp-no-deadlock-handling,hcp-literal")
    return [
        Block(
            (_scene("pair", "pair", n_robots=2, n_objects=4, n_max=2, max_cycles=1500, **area(8)),),
            tuple(scripts[:1]),
            seeds(700),
        ),
        Block(
            (_scene("pair", "pair", n_robots=2, n_objects=4, n_max=2, max_cycles=1500, **area(8)),),
            tuple(scripts[1:]),
            seeds(200),
        ),
        Block(
            (
                _scene(
                    "dense-3",
                    "dense",
                    n_robots=3,
                    n_objects=12,
                    n_max=3,
                    max_cycles=3000,
                    **area(10),
                ),
                _scene(
                    "dense-4",
                    "dense",
                    n_robots=4,
                    n_objects=16,
                    n_max=4,
                    max_cycles=3000,
                    **area(12),
                ),
            ),
            tuple(dense_controllers),
            seeds(30),
        ),
        Block(
            tuple(
                _scene(
                    f"robots-{n}",
                    "robots",
                    n_robots=n,
                    n_objects=8,
                    n_max=2,
                    max_cycles=4000,
                    **area(12),
                )
                for n in (2, 3, 4, 6)
            ),
            tuple(parse_controllers("hcp")),
            seeds(30),
        ),
        Block(
            tuple(
                _scene(
                    f"objects-{m}",
                    "objects",
                    n_robots=3,
                    n_objects=m,
                    n_max=2,
                    max_cycles=4000,
                    **area(12),
                )
                for m in (2, 4, 8, 12)
            ),
            tuple(parse_controllers("hcp")),
            seeds(30),
        ),
        Block(
            (_scene("default-16", "controllers", max_cycles=4000, **area(16)),),
            tuple(parse_controllers("hcp,hcp-no-deadlock-handling,hcp-literal,random,greedy")),
            seeds(20),
        ),
    ]


SUITES = {"standard": 1.0, "smoke": 0.02}


def suite(name: str) -> list[Block]:
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; suites: {', '.join(SUITES)}")
    return standard(SUITES[name])
