"""How far a scene's state graph could shrink by merging states that behave alike: the
coarsest strong bisimulation of the graph ``protocols verify`` explores, under two
observations.

- **with the fairness classes**: states that deliver the same objects and whose steps of each
  transition class lead to alike states. Every property the verifier checks on the graph's
  shape (deadlock, completion reachable, progress under strong fairness) holds in a state
  exactly when it holds in its class, so this is the most any exact merging of states can
  save before the state-local checks (safety, declared sends) are counted.
- **without them**: the same with every step alike. It keeps deadlock and whether completion
  stays reachable, not progress under fairness (nor the state-local checks): what a checker of
  those two properties alone could save.

``python -m benchmarks.verify_quotient SCRIPT --robots N --scene 0:2,1:2``: explores the
scene (untimed) and prints its states and edges and each quotient's classes. The refinement
starts from the states' delivered objects and splits every class by the classes its states'
steps lead to until no class splits (the textbook signature refinement).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Hashable, Sequence

from protocols import load
from protocols.verify.run import parse_scene, verify


def coarsest_bisimulation(
    steps: Sequence[Sequence[tuple[Hashable, int]]], labels: Sequence[Hashable]
) -> list[int]:
    """The class of each state under the coarsest strong bisimulation that keeps ``labels``:
    ``steps[i]`` lists state i's steps as (label, next state). Classes are numbered 0.. in the
    order their first state comes."""
    n = len(labels)
    first: dict[Hashable, int] = {}
    block = [first.setdefault(x, len(first)) for x in labels]
    count = len(first)
    while True:
        sig: dict[tuple[int, frozenset[tuple[Hashable, int]]], int] = {}
        new = [
            sig.setdefault((block[i], frozenset((a, block[j]) for a, j in steps[i])), len(sig))
            for i in range(n)
        ]
        if len(sig) == count:  # each old class kept whole: stable
            return new
        block, count = new, len(sig)


def quotients(script: str, robots: int, scene: list[tuple[int, int]]) -> dict[str, int]:
    """The scene's states and edges, and its classes with and without the fairness classes."""
    objects, n_max = len(scene), max(n for _, n in scene)
    g = verify(load(script), robots, objects, n_max, scene=scene, limit=10**9).last
    classed = [g.edges[i] for i in range(g.size)]
    plain = [[(0, j) for _, j in out] for out in classed]
    delivered = [g.part(i, 3) for i in range(g.size)]
    return {
        "states": g.size,
        "edges": sum(len(out) for out in classed),
        "with fairness": len(set(coarsest_bisimulation(classed, delivered))),
        "without fairness": len(set(coarsest_bisimulation(plain, delivered))),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.verify_quotient", description=__doc__
    )
    parser.add_argument("script", help="a shipped script or a path")
    parser.add_argument("--robots", type=int, required=True, help="N")
    parser.add_argument("--scene", required=True, help="per object subarea:n (e.g. 0:2,1:2)")
    args = parser.parse_args(argv)
    try:
        got = quotients(args.script, args.robots, parse_scene(args.scene))
    except (OSError, ValueError) as exc:
        print(exc, file=sys.stderr)
        return 2
    states = got["states"]
    print(f"{args.script}, N = {args.robots}, scene {args.scene} (untimed)")
    print(f"states {states:,}, edges {got['edges']:,}")
    for name in ("with fairness", "without fairness"):
        k = got[name]
        print(f"classes {name} classes: {k:,} ({states / k:.2f} states a class)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
