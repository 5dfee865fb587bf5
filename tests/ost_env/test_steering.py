"""Group steering on its own: carried groups moved by their steering velocities alone (no
physics), from states taken from stress-grid episodes that stalled.

Each scene is the arguments of one ``GroupSteering.steer`` call of that episode (centres,
destinations and member offsets rounded to the millimetre), stepped on by ``velocity * dt`` per
tick; a group within the delivery tolerance of its destination is delivered and leaves the
scene, as it stops being an obstacle in the World.
"""

from __future__ import annotations

import math

import pytest

from ost_env.world import PhysicsParams, steering
from ost_env.world.steering import Disc, Group, GroupSteering, Member

P = PhysicsParams()

Spec = tuple[int, tuple[float, float], tuple[float, float], list[Member]]
"""Object id, centre, destination, members (the object first)."""


def _group(spec: Spec) -> Group:
    j, (x, y), (dx, dy), members = spec
    ext = max(math.hypot(ox, oy) + r for ox, oy, r in members)
    box = (
        max(r - ox for ox, _, r in members),
        max(r - oy for _, oy, r in members),
        max(ox + r for ox, _, r in members),
        max(oy + r for _, oy, r in members),
    )
    return (j, x, y, dx, dy, tuple(members), ext, box)


def _replay(
    specs: list[Spec],
    still: list[tuple[float, float, float]],
    ticks: int,
    steer: GroupSteering | None = None,
) -> dict[int, int]:
    """Step the groups until all are delivered or ``ticks`` pass: the tick each was delivered."""
    steer = steer or GroupSteering(P)
    groups = [_group(s) for s in specs]
    obstacles: list[Disc] = sorted((x, y, r, 100 + k) for k, (x, y, r) in enumerate(still))
    xs = [d[0] for d in obstacles]
    biggest = max(r for *_, r in still)
    done: dict[int, int] = {}
    for t in range(1, ticks + 1):
        moving = sorted((g[1] + ox, g[2] + oy, r, g[0]) for g in groups for ox, oy, r in g[5])
        vel = steer.steer(groups, obstacles, xs, moving, biggest)
        groups = [(g[0], g[1] + vx * P.dt, g[2] + vy * P.dt, *g[3:])
                  for g, (vx, vy) in zip(groups, vel, strict=True)]  # fmt: skip
        for g in groups:
            if math.hypot(g[3] - g[1], g[4] - g[2]) <= P.delivery_tolerance:
                done[g[0]] = t
        groups = [g for g in groups if g[0] not in done]
        if not groups:
            break
    return done


def test_a_group_blocked_by_a_passing_group_does_not_circle_the_resting_ones() -> None:
    """Stress grid, N = 5, n_max = 5, seed 111, tick 1,640: a group of four (object 4) 1.7 m
    from its destination is blocked by a one-robot group (object 1) passing in front of it,
    follows that group's boundary, is led off to two resting objects and circled them from
    then on (7,746 ticks, 5 of 8 delivered at truncation), never again as close as where it was
    blocked. A follow begun against carried groups alone now ends once they have gone."""
    specs: list[Spec] = [
        (1, (11.534, 15.082), (4.905, 9.126), [(0.0, 0.0, 0.3), (-0.654, 0.177, 0.25)]),
        (4, (7.969, 15.178), (9.647, 15.117),
         [(0.0, 0.0, 0.6), (-0.655, -0.617, 0.25), (0.617, -0.655, 0.25),
          (0.655, 0.617, 0.25), (-0.584, 0.791, 0.25)]),
    ]  # fmt: skip
    done = _replay(specs, [(6.459, 11.983, 0.4), (7.024, 13.964, 0.3)], 3000)
    assert set(done) == {1, 4}, done
    # Object 4 had 1.7 m to go: about 24 strides of 5 cm, a little more waiting for object 1.
    assert done[4] < 100, done
    assert done[1] < 300, done


@pytest.mark.parametrize("squeeze", [True, False])
def test_a_group_in_the_way_of_a_lower_id_steps_aside(
    monkeypatch: pytest.MonkeyPatch, squeeze: bool
) -> None:
    """Stress grid, N = 5, n_max = 5, seed 15, tick 1,090: a one-robot group (object 7) whose
    destination lies under a group of four (object 1) by the left wall follows that group's
    boundary, staying in its way; the group of four, done waiting for it, follows its boundary
    back, and the two moved about together by the wall, neither getting closer (1,146 ticks in
    the episode, 1,100 here). The group of four now waits and object 7 steps out of its
    straight way; the rule alone resolves it (``squeeze=False``: the straight stride keeps
    the full clearance)."""
    if not squeeze:
        monkeypatch.setattr(steering, "SQUEEZE", steering.CLEARANCE)
    specs: list[Spec] = [
        (1, (1.135, 15.262), (5.702, 13.072),
         [(0.0, 0.0, 0.6), (-0.828, 0.394, 0.25), (0.311, 0.933, 0.25),
          (-0.402, -0.805, 0.25), (0.805, -0.402, 0.25)]),
        (7, (2.004, 15.711), (1.278, 15.023), [(0.0, 0.0, 0.3), (0.652, -0.228, 0.25)]),
    ]  # fmt: skip
    still = [(1.234, 17.083, 0.4), (6.924, 17.437, 0.4), (9.235, 18.472, 0.6),
             (14.954, 16.051, 0.7)]  # fmt: skip
    steer = GroupSteering(P)
    # The memory both groups had at that tick: each following the other's boundary.
    steer.steer([_group(s) for s in specs], [], [], [], 0.0)  # creates their tracks
    for j, hit, heading in ((1, 3.802, -2.014), (7, 1.117, -1.048)):
        track = steer._tracks[j]
        track.following, track.hit, track.heading, track.side = True, hit, heading, 1
    done = _replay(specs, still, 3000, steer)
    assert set(done) == {1, 7}, done
    # Object 1 has 5 m to go (100 strides), object 7 waits for it to leave its destination.
    assert max(done.values()) < 300, done
