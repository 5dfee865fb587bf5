"""Motor-schema navigation driving the real World."""

from __future__ import annotations

import numpy as np
import pytest

from ost_env.capabilities import SWIRL, approach_point, navigate
from ost_env.world import ObjectSpec, PhysicsParams, World

P = PhysicsParams()


def _drive(w: World, goals: np.ndarray, ticks: int, **kw: object) -> int:
    """Step until every robot is within 5 cm of its goal; returns the ticks taken."""
    active = np.ones(w.n_robots, dtype=bool)
    for t in range(ticks):
        v = navigate(w.robot_positions, goals, active, P, object_positions=w.object_positions,
                     object_radii=w.object_radii, **kw)  # type: ignore[arg-type]  # fmt: skip
        w.step(v)
        if (np.hypot(*(w.robot_positions - goals).T) < 0.05).all():
            return t
    return ticks


def test_reaches_goal_and_stops_on_it() -> None:
    w = World(P, np.array([[2.0, 3.0]]), [])
    goal = np.array([[9.0, 7.5]])
    t = _drive(w, goal, 300)
    assert t < 120  # ~8.1 m at 1 m/s is 81 ticks plus the slow-down
    for _ in range(50):  # and it stays there without oscillating
        w.step(navigate(w.robot_positions, goal, np.ones(1, bool), P))
        assert np.hypot(*(w.robot_positions[0] - goal[0])) < 0.05
    assert np.hypot(*w.robot_velocities[0]) < 1e-3


@pytest.mark.parametrize("offset", [0.0, 1e-9, 0.05])
def test_head_on_robots_pass_each_other(offset: float) -> None:
    w = World(P, np.array([[5.0, 10.0], [15.0, 10.0 + offset]]), [])
    goals = np.array([[15.0, 10.0 + offset], [5.0, 10.0]])
    assert _drive(w, goals, 300) < 200


def test_goals_near_walls_objects_and_robots_are_reachable() -> None:
    obj = ObjectSpec(location=(10.0, 10.0), destination=(15.0, 15.0), n_required=3)
    w = World(P, np.array([[2.0, 2.0], [18.0, 18.0], [4.0, 16.0]]), [obj])
    rim = approach_point((18.0, 18.0), (10.0, 10.0), P.object_radius(3), P.robot_radius, 0, 1)
    goals = np.array([[P.robot_radius + 0.05] * 2, rim, [4.0, 16.0]])
    assert _drive(w, goals, 400) < 400
    assert w.can_grasp(1, 0)


def test_inactive_robots_get_zero_and_result_is_clipped() -> None:
    pos = np.array([[5.0, 5.0], [5.3, 5.0], [9.0, 9.0]])
    v = navigate(pos, np.array([[19.0, 19.0], [1.0, 1.0], [1.0, 1.0]]),
                 np.array([True, True, False]), P)  # fmt: skip
    assert (np.hypot(*v.T)[:2] <= P.speed + 1e-12).all()
    np.testing.assert_array_equal(v[2], [0.0, 0.0])
    with pytest.raises(ValueError, match="agree"):
        navigate(pos, np.zeros((2, 2)), np.ones(3, bool), P)


def test_approach_slots_are_distinct_and_graspable() -> None:
    for n in range(1, 7):
        r = P.object_radius(n)
        obj = ObjectSpec(location=(10.0, 10.0), destination=(15.0, 15.0), n_required=n)
        slots = np.array([approach_point((0.0, 0.0), (10.0, 10.0), r, P.robot_radius, k, n)
                          for k in range(n)])  # fmt: skip
        w = World(P, slots, [obj])
        assert all(w.can_grasp(i, 0) for i in range(n))
        if n > 1:
            d = np.hypot(*(slots[:, None] - slots[None]).transpose(2, 0, 1))
            np.fill_diagonal(d, np.inf)
            assert d.min() >= 2 * P.robot_radius
    with pytest.raises(ValueError, match="slot"):
        approach_point((0, 0), (1, 1), 0.3, 0.25, 3, 3)


def test_helpers_gather_around_object_and_carry_it() -> None:
    n = 4
    obj = ObjectSpec(location=(10.0, 10.0), destination=(14.0, 6.0), n_required=n)
    starts = np.array([[3.0, 3.0], [17.0, 3.0], [3.0, 17.0], [17.0, 17.0]])
    w = World(P, starts, [obj])
    goals = np.array([approach_point(starts[k], (10.0, 10.0), P.object_radius(n),
                                     P.robot_radius, k, n) for k in range(n)])  # fmt: skip
    _drive(w, goals, 400, goal_objects=np.zeros(n, dtype=np.intp))
    for i in range(n):
        w.grasp(i, 0)
    for _ in range(300):
        w.step(np.zeros((n, 2)))
        if w.delivered_this_step:
            break
    assert w.delivered_this_step == [0]


def _reference(pos, goals, act, p, obj, rad, mask, own, swirl):  # type: ignore[no-untyped-def]
    """The schema as documented, on Python floats, over every robot-disc pair in index order
    and every wall: a brute-force reference for the compiled kernel."""
    r, cap, speed, slow = p.robot_radius, p.avoid_range, p.speed, 3.0 * p.step_length
    scale = p.avoid_gain * speed
    n = len(pos)
    discs = [(float(x), float(y), 2 * r, i) for i, (x, y) in enumerate(pos)]
    discs += [(float(x), float(y), float(rad[k]) + r, n + k)
              for k, (x, y) in enumerate(obj) if mask[k]]  # fmt: skip
    out = np.zeros((n, 2))
    for i in range(n):
        if not act[i]:
            continue
        x, y = float(pos[i, 0]), float(pos[i, 1])
        gx, gy = float(goals[i, 0]), float(goals[i, 1])
        d_goal = float(np.hypot(gx - x, gy - y))
        v = (
            np.zeros(2)
            if d_goal == 0
            else np.array([gx - x, gy - y]) / d_goal * speed * min(1.0, d_goal / slow)
        )
        push = np.zeros(2)
        for ox, oy, touch, j in discs:
            if j == i or (own[i] >= 0 and j == n + own[i]):
                continue
            d = float(np.hypot(x - ox, y - oy))
            gap = d - touch
            reach = min(float(np.hypot(gx - ox, gy - oy)) - touch, cap)
            if d > 0 and max(gap, 0.0) < reach:
                push += scale * (1 - gap / reach) * np.array([x - ox, y - oy]) / d
        v += push + swirl * np.array([-push[1], push[0]])
        # Walls: left, bottom (push +), right, top (push -); reach is the goal's gap, capped.
        for axis, c, g, far in ((0, x, gx, p.area_width), (1, y, gy, p.area_height)):
            for gap, reach, sign in ((c - r, g - r, 1.0), (far - r - c, far - r - g, -1.0)):
                reach = min(reach, cap)
                if max(gap, 0.0) < reach:
                    v[axis] += sign * scale * (1 - gap / reach)
        s = float(np.hypot(*v))
        out[i] = v * (speed / s) if s > speed else v
    return out


def _random_scene(seed: int, n: int, m: int, side: float) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-0.2, side + 0.2, size=(n, 2))  # a few robots pressed past a wall
    goals = rng.uniform(0.0, side, size=(n, 2))
    if n > 2:
        pos[1] = pos[0]  # coincident centres push nothing
        goals[2] = pos[2]  # a robot on its goal
    obj = rng.uniform(0.0, side, size=(m, 2))
    rad = rng.uniform(0.3, 0.7, size=m)
    return pos, goals, obj, rad, rng.random(m) < 0.8, rng.integers(-1, m, size=n), rng.random(n)


@pytest.mark.parametrize(("n", "m", "side"), [(1, 0, 5.0), (3, 2, 4.0), (8, 16, 20.0),
                                              (12, 30, 6.0), (200, 150, 40.0)])  # fmt: skip
@pytest.mark.parametrize("swirl", [0.5, 0.0])
def test_navigation_matches_a_brute_force_reference(
    n: int, m: int, side: float, swirl: float
) -> None:
    p = PhysicsParams(area_width=side, area_height=side)
    pushed = 0
    for seed in range(4):
        pos, goals, obj, rad, mask, own, u = _random_scene(seed, n, m, side)
        act = u < 0.85
        kw = dict(object_positions=obj, object_radii=rad, object_mask=mask, goal_objects=own)
        got = navigate(pos, goals, act, p, swirl=swirl, **kw)  # type: ignore[arg-type]
        want = _reference(pos, goals, act, p, obj, rad, mask, own, swirl)
        # The kernel sums a robot's repulsions in x order, the reference in index order.
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
        assert (got[~act] == 0.0).all()
        free = navigate(pos, goals, act, PhysicsParams(area_width=side, area_height=side,
                                                       avoid_gain=0.0))  # fmt: skip
        pushed += int((np.abs(got - free).max(axis=1) > 1e-3).sum())
    if n >= 8:
        assert pushed > 0  # the scenes exercise the repulsions


def test_obstacle_dead_ahead_analytic() -> None:
    """One object on the line to the goal: the push is straight back, the swirl turns it to
    the robot's right, by the formula's closed form."""
    p = PhysicsParams()
    pos, goal = np.array([[5.0, 10.0]]), np.array([[15.0, 10.0]])
    obj, rad = np.array([[6.0, 10.0]]), np.array([0.4])
    gap = 1.0 - (0.4 + p.robot_radius)
    f = p.avoid_gain * p.speed * (1.0 - gap / p.avoid_range)  # reach: capped at avoid_range
    got = navigate(pos, goal, np.ones(1, bool), p, object_positions=obj, object_radii=rad)
    want = np.array([p.speed - f, -SWIRL * f])
    s = np.hypot(*want)
    want = want * min(1.0, p.speed / s)
    np.testing.assert_allclose(got[0], want, rtol=0, atol=1e-14)
    assert got[0, 1] < 0  # sidesteps to the right of its heading
    # Its own goal object does not repel it at all.
    own = navigate(pos, goal, np.ones(1, bool), p, object_positions=obj, object_radii=rad,
                   goal_objects=np.array([0]))  # fmt: skip
    np.testing.assert_array_equal(own[0], [p.speed, 0.0])


def test_robot_between_two_walls_analytic() -> None:
    """A 1 m corridor: centred, both walls push equally and cancel; off-centre, only the nearer
    wall pushes (the farther one's gap exceeds the goal's own gap to it, the reach)."""
    p = PhysicsParams(area_width=1.0, area_height=20.0)
    r, cap, scale = p.robot_radius, p.avoid_range, p.avoid_gain * p.speed
    goal = np.array([[0.5, 19.0]])
    centred = navigate(np.array([[0.5, 10.0]]), goal, np.ones(1, bool), p)
    np.testing.assert_allclose(centred[0], [0.0, p.speed], rtol=0, atol=1e-15)
    x = 0.4  # gaps 0.15 (left) and 0.35 (right); the goal's gaps 0.25 each cap the reach
    got = navigate(np.array([[x, 10.0]]), goal, np.ones(1, bool), p)
    reach = min(0.5 - r, cap)
    assert 1.0 - r - x > reach  # the right wall is out of reach
    push = scale * (1 - (x - r) / reach)
    to_goal = np.array([0.5 - x, 9.0])  # farther than the slow-down distance: top speed
    want = to_goal / np.hypot(*to_goal) * p.speed + [push, 0.0]
    want *= min(1.0, p.speed / np.hypot(*want))
    np.testing.assert_allclose(got[0], want, rtol=0, atol=1e-14)
    assert got[0, 0] > 0  # pushed away from the nearer, left wall


def test_goal_object_minus_one_still_feels_the_last_robot() -> None:
    # -1 once excluded disc n - 1 (the last robot).
    pos = np.array([[5.0, 5.0], [9.0, 9.0], [5.6, 5.0]])
    goals = np.array([[5.0, 8.0], [9.0, 9.0], [5.6, 5.0]])
    kw = dict(object_positions=np.array([[15.0, 15.0]]), object_radii=np.array([0.4]),
              goal_objects=np.array([-1, -1, -1]))  # fmt: skip
    got = navigate(pos, goals, np.ones(3, bool), P, **kw)  # type: ignore[arg-type]
    assert got[0, 0] < 0  # pushed away from robot 2, on its right


def test_every_wall_repels_a_robot_near_it() -> None:
    """A robot 0.25 m from each wall, heading for a goal further from that wall and along it,
    is pushed away from the wall: its away-from-wall speed exceeds the push-free one."""
    p = PhysicsParams()
    w, h = p.area_width, p.area_height
    pos = np.array([[0.5, 10.0], [w - 0.5, 10.0], [10.0, 0.5], [10.0, h - 0.5]])
    goals = np.array([[2.0, 15.0], [w - 2.0, 15.0], [15.0, 2.0], [15.0, h - 2.0]])
    away = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    active = np.ones(4, dtype=bool)
    pushed = (navigate(pos, goals, active, p) * away).sum(axis=1)
    free = (navigate(pos, goals, active, PhysicsParams(avoid_gain=0.0)) * away).sum(axis=1)
    assert (pushed > free + 0.05).all(), (pushed, free)


def test_bad_shapes_raise() -> None:
    pos = np.zeros((2, 2))
    with pytest.raises(ValueError, match="goal_objects"):
        navigate(pos, pos, np.ones(2, bool), P, goal_objects=np.zeros(3, dtype=np.intp))
    with pytest.raises(ValueError, match="object_radii"):
        navigate(pos, pos, np.ones(2, bool), P, object_positions=np.ones((2, 2)))
    with pytest.raises(ValueError, match="object_mask"):
        navigate(pos, pos, np.ones(2, bool), P, object_positions=np.ones((2, 2)),
                 object_radii=np.ones(2), object_mask=np.ones(3, bool))  # fmt: skip
