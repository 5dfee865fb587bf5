"""Hand-built physics scenes for World: carrying, delivery, walls, grasping, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from ost_env.capabilities import navigate
from ost_env.world import (
    AT_ORIGIN,
    CARRIED,
    DELIVERED,
    ObjectSpec,
    PhysicsParams,
    World,
    generate_objects,
    partition,
    robot_starts,
)

P = PhysicsParams()


def _two_helpers(n_required: int = 2) -> World:
    """One object at (5, 5) bound for (10, 5), a robot touching it on each side."""
    obj = ObjectSpec(location=(5.0, 5.0), destination=(10.0, 5.0), n_required=n_required)
    ring = P.object_radius(n_required) + P.robot_radius + 0.05
    return World(P, np.array([[5.0 - ring, 5.0], [5.0, 5.0 + ring]]), [obj])


def test_object_needing_two_does_not_move_with_one_holder() -> None:
    w = _two_helpers()
    w.grasp(0, 0)
    start = w.robot_positions.copy()
    assert w.holding(0) == 0 and w.holders(0) == frozenset({0})
    for _ in range(100):
        # The holder's own command is ignored; the free robot stays away.
        w.step(np.array([[1.0, 0.0], [0.0, 0.0]]))
        assert w.object_status[0] == AT_ORIGIN and not w.object_moving[0]
    np.testing.assert_array_equal(w.object_positions, [[5.0, 5.0]])
    np.testing.assert_allclose(w.robot_positions, start, atol=1e-9)


def test_two_holders_carry_at_carry_speed_and_deliver_without_overshoot() -> None:
    w = _two_helpers()
    w.grasp(0, 0)
    w.grasp(1, 0)
    assert w.object_status[0] == CARRIED
    offsets = w.robot_positions - w.object_positions[0]
    prev_x = 5.0
    ticks = 0
    while w.object_status[0] != DELIVERED:
        w.step(np.zeros((2, 2)))
        ticks += 1
        x = float(w.object_positions[0, 0])
        assert w.object_positions[0, 1] == pytest.approx(5.0, abs=1e-12)
        assert x - prev_x == pytest.approx(P.carry_speed * P.dt, rel=1e-9)
        assert x <= 10.0
        # Holders ride rigidly at their grasp offsets.
        np.testing.assert_allclose(w.robot_positions - w.object_positions[0], offsets, atol=1e-6)
        prev_x = x
        assert ticks < 200
    assert w.delivered_this_step == [0]
    assert 10.0 - float(w.object_positions[0, 0]) <= P.delivery_tolerance
    # 90 strides of 5 cm reach tolerance exactly; float sums may need one more.
    assert ticks - round((5.0 - P.delivery_tolerance) / (P.carry_speed * P.dt)) in (0, 1)
    # Delivered: it stays put, holders stay attached until released, then nothing collides.
    final = w.object_positions.copy()
    w.step(np.zeros((2, 2)))
    assert w.delivered_this_step == []
    np.testing.assert_array_equal(w.object_positions, final)
    assert w.holders(0) == frozenset({0, 1})
    w.release(0)
    w.release(1)
    assert not w.can_grasp(0, 0)
    # A delivered object is no obstacle: robot 0 drives straight through it.
    for _ in range(40):
        w.step(np.array([[1.0, 0.0], [0.0, 0.0]]))
    assert w.robot_positions[0, 0] > final[0, 0] + 1.0


def test_short_last_stride_lands_inside_tolerance() -> None:
    p = PhysicsParams(delivery_tolerance=0.01)
    obj = ObjectSpec(location=(5.0, 5.0), destination=(5.123, 5.0), n_required=1)
    ring = p.object_radius(1) + p.robot_radius
    w = World(p, np.array([[5.0 - ring, 5.0]]), [obj])
    w.grasp(0, 0)
    xs = []
    for _ in range(5):
        w.step(np.zeros((1, 2)))
        xs.append(float(w.object_positions[0, 0]))
    assert w.object_status[0] == DELIVERED
    assert max(xs) <= 5.123 + 1e-12
    assert abs(xs[-1] - 5.123) <= 0.01


def test_release_stops_a_moving_object() -> None:
    w = _two_helpers()
    w.grasp(0, 0)
    w.grasp(1, 0)
    for _ in range(10):
        w.step(np.zeros((2, 2)))
    w.release(1)
    assert w.object_status[0] == AT_ORIGIN
    here = w.object_positions.copy()
    for _ in range(20):
        w.step(np.zeros((2, 2)))
    np.testing.assert_array_equal(w.object_positions, here)


def test_robot_driven_into_wall_stays_inside() -> None:
    starts = np.array([[1.0, 1.0], [19.0, 10.0], [10.0, 19.5], [0.5, 19.5]])
    w = World(P, starts, [])
    push = np.array([[-1.0, -1.0], [5.0, 0.0], [0.0, 3.0], [-1.0, 1.0]])
    for _ in range(200):
        w.step(push)
        # Impact overlap is at most one substep's travel; the wall then pushes the robot out.
        assert w.all_inside()
        assert w.robot_positions.min() >= P.robot_radius - 0.015
    # Pressed against the wall for good, the overlap settles below 5 mm.
    assert w.all_inside(tol=5e-3)
    np.testing.assert_allclose(w.robot_positions[0], [P.robot_radius] * 2, atol=5e-3)
    assert w.robot_positions[1, 0] == pytest.approx(20.0 - P.robot_radius, abs=5e-3)


def test_robots_cannot_push_objects() -> None:
    obj = ObjectSpec(location=(5.0, 5.0), destination=(9.0, 9.0), n_required=1)
    w = World(P, np.array([[3.0, 5.0]]), [obj])
    for _ in range(100):
        w.step(np.array([[1.0, 0.0]]))
    np.testing.assert_array_equal(w.object_positions, [[5.0, 5.0]])
    gap = 5.0 - w.robot_positions[0, 0] - P.robot_radius - P.object_radius(1)
    assert -5e-3 <= gap <= 1e-3


def test_speed_is_clipped() -> None:
    w = World(P, np.array([[5.0, 5.0]]), [])
    w.step(np.array([[30.0, 40.0]]))
    np.testing.assert_allclose(w.robot_positions[0], [5.0 + 0.06, 5.0 + 0.08], atol=1e-12)
    np.testing.assert_allclose(np.hypot(*w.robot_velocities[0]), P.speed)


def test_grasp_rules() -> None:
    w = _two_helpers()
    far = World(P, np.array([[1.0, 1.0]]), [ObjectSpec((5.0, 5.0), (9.0, 9.0), 1)])
    assert not far.can_grasp(0, 0)
    with pytest.raises(ValueError, match="cannot grasp"):
        far.grasp(0, 0)
    w.grasp(0, 0)
    with pytest.raises(ValueError, match="already holds"):
        w.grasp(0, 0)
    with pytest.raises(ValueError, match="robot id"):
        w.grasp(5, 0)
    with pytest.raises(ValueError, match="object id"):
        w.can_grasp(1, 3)
    w.release(0)
    w.release(0)  # releasing twice is harmless
    assert w.holding(0) is None


def test_bad_inputs_raise() -> None:
    w = _two_helpers()
    with pytest.raises(ValueError, match="shape"):
        w.step(np.zeros((3, 2)))
    before = w.robot_positions.copy()
    with pytest.raises(ValueError, match="finite"):
        w.step(np.array([[np.nan, 0.0], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="finite"):
        w.step(np.array([[np.inf, 0.0], [0.0, 0.0]]))
    np.testing.assert_array_equal(w.robot_positions, before)
    with pytest.raises(ValueError, match="robot_starts"):
        World(P, np.array([[0.1, 5.0]]), [])
    with pytest.raises(ValueError, match="does not fit"):
        World(P, np.array([[5.0, 5.0]]), [ObjectSpec((19.9, 5.0), (1.0, 1.0), 1)])
    with pytest.raises(ValueError):
        w.robot_positions[0, 0] = 1.0  # read-only view


@pytest.mark.parametrize(
    ("field", "value"),
    [("speed", -1.0), ("dt", 0.0), ("substeps", 0), ("substeps", 2.0), ("area_width", np.inf),
     ("grasp_margin", -0.1), ("carry_speed", 2.0), ("robot_radius", 10.0), ("avoid_gain", True)],
)  # fmt: skip
def test_bad_params_raise_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        PhysicsParams(**{field: value})  # type: ignore[arg-type]


def test_params_derived_quantities() -> None:
    assert P.step_length == pytest.approx(0.1)
    assert P.diagonal == pytest.approx(20.0 * 2**0.5)
    assert P.object_radius(3) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="n must be"):
        P.object_radius(0)


def _busy_world() -> World:
    starts = robot_starts(P, partition(8, P.area_width, P.area_height))
    objs = generate_objects(np.random.default_rng(7), 10, 3, P, starts)
    return World(P, starts, objs)


def _run(w: World, ticks: int) -> list[np.ndarray]:
    rng = np.random.default_rng(11)
    goals = rng.uniform(1.0, 19.0, size=(w.n_robots, 2))
    for t in range(ticks):
        if t % 50 == 0:
            goals = rng.uniform(1.0, 19.0, size=(w.n_robots, 2))
        v = navigate(
            w.robot_positions, goals, np.ones(w.n_robots, bool), P,
            object_positions=w.object_positions, object_radii=w.object_radii,
        )  # fmt: skip
        w.step(v)
        for i in range(w.n_robots):
            for j in range(w.n_objects):
                if w.holding(i) is None and w.can_grasp(i, j):
                    w.grasp(i, j)
        for j in w.delivered_this_step:
            for i in sorted(w.holders(j)):
                w.release(i)
    return [w.robot_positions.copy(), w.robot_velocities.copy(),
            w.object_positions.copy(), w.object_status.copy()]  # fmt: skip


def test_determinism_bit_identical() -> None:
    a, b = _run(_busy_world(), 500), _run(_busy_world(), 500)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)


def test_invariants_hold_in_busy_scene() -> None:
    w = _busy_world()
    _run(w, 300)
    assert w.all_inside(tol=5e-3)
    # Free robots never overlap one another by more than a few millimetres.
    d = np.hypot(*(w.robot_positions[:, None] - w.robot_positions[None]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 2 * P.robot_radius - 1e-2


def test_finite_check_sees_nan_anywhere_and_accepts_huge_finite_commands() -> None:
    w = _two_helpers()
    before = w.robot_positions.copy()
    with pytest.raises(ValueError, match="finite"):
        w.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(ValueError, match="finite"):
        w.step(np.array([[np.nan, 0.0], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="finite"):
        w.step(np.array([[0.0, 0.0], [0.0, -np.inf]]))
    with pytest.raises(ValueError, match="finite"):
        w.step(np.array([[np.inf, np.nan], [0.0, 0.0]]))
    np.testing.assert_array_equal(w.robot_positions, before)
    # Speeds whose sum overflows are still finite: clipped to top speed, not rejected.
    w.step(np.array([[-1e308, 0.0], [0.0, 1e308]]))
    np.testing.assert_allclose(w.robot_positions - before, [[-0.1, 0.0], [0.0, 0.1]])


def _scripted_run(n: int, m: int, seed: int, ticks: int, replan: bool) -> list[tuple[object, ...]]:
    """A scene with many grasps, releases and deliveries; every public array after every tick.

    With ``replan`` the carry plan is thrown away before each step, as if nothing were cached.
    """
    side = 20.0 * (n / 8) ** 0.5
    p = PhysicsParams(area_width=side, area_height=side)
    starts = robot_starts(p, partition(n, side, side))
    w = World(p, starts, generate_objects(np.random.default_rng(seed), m, 3, p, starts))
    rng = np.random.default_rng(seed + 100)
    snaps: list[tuple[object, ...]] = []
    for _ in range(ticks):
        pos, opos = w.robot_positions, w.object_positions
        v = np.zeros((n, 2))
        for i in range(n):
            if w.holding(i) is not None:
                if rng.random() < 0.01:
                    w.release(i)
                continue
            d = opos - pos[i]
            dist = np.hypot(d[:, 0], d[:, 1])
            dist[w.object_status == DELIVERED] = np.inf
            j = int(np.argmin(dist))
            if w.can_grasp(i, j) and rng.random() < 0.5:
                w.grasp(i, j)
            elif np.isfinite(dist[j]):
                # Some commands a rounding or more above top speed, to be clipped.
                v[i] = d[j] / max(dist[j], 1e-9) * rng.choice([0.5, 1.0, 1.0 + 1e-16, 1.3])
        if replan:
            w._carrying.invalidate()  # white-box: defeat the cache
        w.step(v)
        snaps.append((w.robot_positions.tobytes(), w.robot_velocities.tobytes(),
                      w.object_positions.tobytes(), w.object_status.tobytes(),
                      w.object_moving.tobytes(), w.robot_holding.tobytes(),
                      tuple(w.delivered_this_step)))  # fmt: skip
    assert (w.object_status == DELIVERED).any() and (w.robot_holding >= 0).sum() >= n // 2
    return snaps


@pytest.mark.parametrize(("n", "m", "ticks"), [(8, 16, 800), (40, 80, 400)])
def test_the_cached_carry_plan_changes_nothing(n: int, m: int, ticks: int) -> None:
    ref = _scripted_run(n, m, 0, ticks, replan=True)
    assert _scripted_run(n, m, 0, ticks, replan=False) == ref


def test_plan_follows_grasp_release_and_delivery() -> None:
    w = _two_helpers()
    w.grasp(0, 0)
    w.step(np.zeros((2, 2)))
    assert not w.object_moving[0]
    w.grasp(1, 0)
    w.step(np.zeros((2, 2)))
    assert w.object_moving[0] and w.object_positions[0, 0] > 5.0
    w.release(1)
    x = float(w.object_positions[0, 0])
    w.step(np.zeros((2, 2)))
    assert not w.object_moving[0] and w.object_positions[0, 0] == x
    # The holder that stayed rides no more: it keeps its offset to the resting object.
    w.grasp(1, 0)
    while w.object_status[0] != DELIVERED:
        w.step(np.zeros((2, 2)))
        assert w.object_moving[0]
    assert w.delivered_this_step == [0]
    final = w.object_positions.copy()
    w.step(np.zeros((2, 2)))
    assert not w.object_moving[0] and w.delivered_this_step == []
    np.testing.assert_array_equal(w.object_positions, final)
    w.release(0)
    w.release(1)
    w.step(np.array([[0.0, 1.0], [0.0, 0.0]]))
    assert not w.object_moving.any() and w.robot_positions[0, 1] > 5.0
