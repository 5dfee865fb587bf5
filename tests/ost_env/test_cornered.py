"""Which free robots a carried group may not push (:func:`ost_env.world.cornered.cornered`),
on analytic cases: distances chosen on either side of the touching gap."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest

from ost_env.world.cornered import ANY, TOUCH, cornered
from ost_env.world.steering import Disc

R = 0.25  # robot radius
W, H = 20.0, 20.0


def _backed(
    free: Sequence[tuple[float, float]],
    still: Sequence[Disc] = (),
    moving: Sequence[Disc] = (),
) -> list[tuple[float, float, int]]:
    ordered = sorted(still)
    return cornered(free, R, ordered, [d[0] for d in ordered], moving, 1.0, W, H)


def test_a_robot_in_the_open_is_not_backed() -> None:
    assert _backed([(10.0, 10.0)], still=[(12.0, 10.0, 1.0, 3)]) == []


def test_a_robot_touching_a_still_disc_is_backed_for_every_group() -> None:
    gap = TOUCH * 0.9
    assert _backed([(10.0, 10.0)], still=[(10.0 + R + 1.0 + gap, 10.0, 1.0, 3)]) == [
        (10.0, 10.0, ANY)
    ]
    far = TOUCH * 1.1
    assert _backed([(10.0, 10.0)], still=[(10.0 + R + 1.0 + far, 10.0, 1.0, 3)]) == []


def test_a_robot_by_each_wall_is_backed() -> None:
    near = R + TOUCH * 0.9
    for x, y in ((near, 10.0), (10.0, near), (W - near, 10.0), (10.0, H - near)):
        assert _backed([(x, y)]) == [(x, y, ANY)]
    assert _backed([(R + TOUCH * 1.1, 10.0)]) == []


def test_a_robot_touching_one_group_is_backed_by_that_group_only() -> None:
    member: Disc = (10.0 + 2 * R + 0.01, 10.0, R, 4)
    assert _backed([(10.0, 10.0)], moving=[member]) == [(10.0, 10.0, 4)]


def test_a_robot_between_two_groups_is_backed_for_both() -> None:
    a: Disc = (10.0 + 2 * R + 0.01, 10.0, R, 4)
    b: Disc = (10.0 - 2 * R - 0.01, 10.0, R, 5)
    assert _backed([(10.0, 10.0)], moving=[a, b]) == [(10.0, 10.0, ANY)]
    # Two members of the same group: still that group's to push.
    c: Disc = (10.0, 10.0 + 2 * R + 0.01, R, 4)
    assert _backed([(10.0, 10.0)], moving=[a, c]) == [(10.0, 10.0, 4)]


def test_a_chain_of_touching_robots_against_a_wall_is_backed_throughout() -> None:
    chain = [(R + 0.01 + k * (2 * R + 0.02), 10.0) for k in range(4)]
    assert [b for *_, b in _backed(chain)] == [ANY] * 4
    # A gap in the chain: the robots beyond it are free to be pushed.
    broken = chain[:2] + [(x + 0.5, y) for x, y in chain[2:]]
    assert [(x, b) for x, _, b in _backed(broken)] == [(chain[0][0], ANY), (chain[1][0], ANY)]


def _brute_force(
    free: Sequence[tuple[float, float]], still: Sequence[Disc], moving: Sequence[Disc]
) -> list[tuple[float, float, int]]:
    """Every pair tried, and the chain rule applied until nothing changes."""
    backer: list[int | None] = []
    for x, y in free:
        near_fixed = min(x, y, W - x, H - y) - R < TOUCH or any(
            math.hypot(cx - x, cy - y) - R - cr < TOUCH for cx, cy, cr, _ in still
        )
        groups = {j for cx, cy, cr, j in moving if math.hypot(cx - x, cy - y) - R - cr < TOUCH}
        if near_fixed or len(groups) > 1:
            backer.append(ANY)
        else:
            backer.append(groups.pop() if groups else None)
    changed = True
    while changed:
        changed = False
        for i, (x, y) in enumerate(free):
            if backer[i] != ANY and any(
                backer[k] == ANY and k != i and math.hypot(u - x, v - y) < 2 * R + TOUCH
                for k, (u, v) in enumerate(free)
            ):
                backer[i], changed = ANY, True
    return [(x, y, b) for (x, y), b in zip(free, backer, strict=True) if b is not None]


@pytest.mark.parametrize("seed", range(20))
def test_random_crowds_match_a_brute_force_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # A crowded 5 m x 5 m corner, so that touches and chains are common.
    free = [tuple(p) for p in rng.uniform(0.0, 5.0, (25, 2)).tolist()]
    still: list[Disc] = [(*rng.uniform(0.0, 5.0, 2).tolist(), 0.6, k) for k in range(3)]
    moving: list[Disc] = sorted(
        (*rng.uniform(0.0, 5.0, 2).tolist(), float(rng.choice([R, 0.5])), int(rng.integers(2)))
        for _ in range(6)
    )
    got = _backed(free, still, moving)
    assert got == _brute_force(free, still, moving)
    assert any(b == ANY for *_, b in got) and len(got) < len(free)
