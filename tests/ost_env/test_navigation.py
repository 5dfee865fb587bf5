"""Motor-schema navigation driving the real World."""

from __future__ import annotations

import numpy as np
import pytest

from ost_env.capabilities import approach_point, navigate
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


def test_navigation_paths_agree() -> None:
    rng = np.random.default_rng(5)
    pos = rng.uniform(1, 39, size=(200, 2))
    goals = rng.uniform(1, 39, size=(200, 2))
    obj = rng.uniform(1, 39, size=(150, 2))
    rad = rng.uniform(0.3, 0.7, size=150)
    p = PhysicsParams(area_width=40.0, area_height=40.0)
    kw = dict(object_positions=obj, object_radii=rad, object_mask=rng.random(150) < 0.9,
              goal_objects=rng.integers(-1, 150, size=200))  # fmt: skip
    dense = navigate(pos, goals, np.ones(200, bool), p, method="dense", **kw)  # type: ignore[arg-type]
    hashed = navigate(pos, goals, np.ones(200, bool), p, method="hash", **kw)  # type: ignore[arg-type]
    # Row sums and bincount add in different orders: equal up to rounding, not bit for bit.
    np.testing.assert_allclose(dense, hashed, rtol=0, atol=1e-12)
    assert np.abs(dense).max() > 0.1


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
def test_python_path_agrees_with_numpy_paths(n: int, m: int, side: float, swirl: float) -> None:
    p = PhysicsParams(area_width=side, area_height=side)
    for seed in range(4):
        pos, goals, obj, rad, mask, own, u = _random_scene(seed, n, m, side)
        kw = dict(object_positions=obj, object_radii=rad, object_mask=mask, goal_objects=own,
                  swirl=swirl) if m else {"swirl": swirl}  # fmt: skip
        act = u < 0.85
        out = {method: navigate(pos, goals, act, p, method=method, **kw)  # type: ignore[arg-type]
               for method in ("dense", "hash", "python")}  # fmt: skip
        for method in ("hash", "python"):
            np.testing.assert_allclose(out[method], out["dense"], rtol=0, atol=1e-12)
        assert (out["python"][~act] == 0.0).all()


def test_goal_object_minus_one_still_feels_the_last_robot() -> None:
    # -1 once excluded disc n - 1 (the last robot) on the hash path.
    pos = np.array([[5.0, 5.0], [9.0, 9.0], [5.6, 5.0]])
    goals = np.array([[5.0, 8.0], [9.0, 9.0], [5.6, 5.0]])
    kw = dict(object_positions=np.array([[15.0, 15.0]]), object_radii=np.array([0.4]),
              goal_objects=np.array([-1, -1, -1]))  # fmt: skip
    act = np.ones(3, bool)
    out = {m: navigate(pos, goals, act, P, method=m, **kw)  # type: ignore[arg-type]
           for m in ("dense", "hash", "python")}  # fmt: skip
    assert out["dense"][0, 0] < 0  # pushed away from robot 2, on its right
    for m in ("hash", "python"):
        np.testing.assert_allclose(out[m], out["dense"], rtol=0, atol=1e-12)


def test_auto_picks_by_size_only() -> None:
    small = _random_scene(1, 8, 16, 20.0)
    big = _random_scene(1, 200, 150, 40.0)
    for (pos, goals, obj, rad, mask, own, _), side, path in ((small, 20.0, "python"),
                                                              (big, 40.0, "hash")):  # fmt: skip
        p = PhysicsParams(area_width=side, area_height=side)
        kw = dict(object_positions=obj, object_radii=rad, object_mask=mask, goal_objects=own)
        act = np.ones(len(pos), bool)
        auto = navigate(pos, goals, act, p, **kw)  # type: ignore[arg-type]
        np.testing.assert_array_equal(auto, navigate(pos, goals, act, p, method=path, **kw))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="method"):
        navigate(small[0], small[1], np.ones(8, bool), P, method="fast")  # type: ignore[arg-type]


@pytest.mark.parametrize("method", ["python", "dense", "hash"])
def test_every_wall_repels_a_robot_near_it(method):
    """A robot 0.25 m from each wall, heading for a goal further from that wall and along it,
    is pushed away from the wall: its away-from-wall speed exceeds the push-free one."""
    p = PhysicsParams()
    w, h = p.area_width, p.area_height
    pos = np.array([[0.5, 10.0], [w - 0.5, 10.0], [10.0, 0.5], [10.0, h - 0.5]])
    goals = np.array([[2.0, 15.0], [w - 2.0, 15.0], [15.0, 2.0], [15.0, h - 2.0]])
    away = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    active = np.ones(4, dtype=bool)
    pushed = (navigate(pos, goals, active, p, method=method) * away).sum(axis=1)
    free = (navigate(pos, goals, active, PhysicsParams(avoid_gain=0.0), method=method) * away).sum(
        axis=1
    )
    assert (pushed > free + 0.05).all(), (pushed, free)
