"""Rigid carrying, measured on every tick: holders keep their places, carried groups collide
with (and steer round) what they meet, nothing overlaps, nothing outruns its top speed.

Each scene is built by hand in a World and watched by
:class:`ost_env.invariants.InvariantCheck`, which
measures from positions alone; tolerances are the World's stated ones (PhysicsParams)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest

from ost_env.invariants import InvariantCheck, watch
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


def _ring(n: int) -> float:
    """Distance from an object's centre at which a robot waits to grasp it."""
    return P.object_radius(n) + P.robot_radius + 0.05


def _scene(
    loc: tuple[float, float],
    dst: tuple[float, float],
    n: int,
    angles_deg: list[float],
    others: Sequence[ObjectSpec] = (),
    free: Sequence[tuple[float, float]] = (),
) -> tuple[World, InvariantCheck]:
    """Object 0 at ``loc`` bound for ``dst``, with one holder per angle (robots 0..k-1, all
    grasping), resting ``others`` (objects 1..) and free robots at ``free`` (robots k..)."""
    ring = _ring(n)
    rad = [math.radians(a) for a in angles_deg]
    holders = [(loc[0] + ring * math.cos(a), loc[1] + ring * math.sin(a)) for a in rad]
    w = World(P, np.array(holders + list(free)), [ObjectSpec(loc, dst, n), *others])
    for i in range(len(holders)):
        w.grasp(i, 0)
    return w, watch(w)


def _carry(w: World, check: InvariantCheck, ticks: int, v: np.ndarray | None = None) -> int:
    """Step until object 0 is delivered (or ``ticks`` pass); the tick it was delivered, or -1."""
    cmd = np.zeros((w.n_robots, 2)) if v is None else v
    for t in range(1, ticks + 1):
        w.step(cmd)
        if w.object_status[0] == DELIVERED:
            return t
    return -1


def _clean(check: InvariantCheck) -> None:
    assert check.violations() == []


def test_open_ground_group_moves_rigidly_at_carry_speed() -> None:
    w, check = _scene((5.0, 10.0), (15.0, 12.0), 3, [0.0, 120.0, 240.0])
    start = w.robot_positions - w.object_positions[0]
    t = _carry(w, check, 400)
    # Straight at carry speed: (distance - tolerance) / stride ticks, plus at most one.
    ideal = (math.hypot(10.0, 2.0) - P.delivery_tolerance) / (P.carry_speed * P.dt)
    assert 0 <= t - ideal <= 1
    np.testing.assert_allclose(w.robot_positions - w.object_positions[0], start, atol=1e-9)
    _clean(check)


def test_group_goes_round_a_resting_object_square_in_its_way() -> None:
    # The obstacle sits on the straight line, and the group is mirror-symmetric about it.
    block = ObjectSpec((10.0, 10.0), (1.0, 1.0), 3)
    w, check = _scene((6.0, 10.0), (14.0, 10.0), 2, [90.0, 270.0], [block])
    t = _carry(w, check, 600)
    assert t > 0, "the group never got round the obstacle"
    # A detour, but a bounded one: far less than twice the straight run.
    assert t < 2 * (8.0 - P.delivery_tolerance) / (P.carry_speed * P.dt)
    np.testing.assert_array_equal(w.object_positions[1], [10.0, 10.0])
    assert w.object_status[1] == AT_ORIGIN
    _clean(check)


def test_an_obstacle_in_the_notch_between_object_and_holder_does_not_wedge_the_group() -> None:
    # One holder below and behind: the straight path takes the obstacle into the notch between
    # the object and its holder, where both touch it at once and a straight push stalls.
    block = ObjectSpec((8.0, 9.55), (1.0, 1.0), 2)
    w, check = _scene((5.0, 10.0), (12.0, 10.0), 1, [-112.0], [block])
    assert _carry(w, check, 600) > 0
    np.testing.assert_array_equal(w.object_positions[1], [8.0, 9.55])
    _clean(check)


def test_a_holder_whose_path_crosses_a_resting_object_is_not_left_behind() -> None:
    # Only the lower holder's path meets the obstacle: without a rigid group the object would
    # go on and leave that holder caught on it.
    ring = _ring(2)
    block = ObjectSpec((9.0, 10.0 - ring - 0.3), (1.0, 1.0), 1)
    w, check = _scene((5.0, 10.0), (14.0, 10.0), 2, [90.0, 270.0], [block])
    assert _carry(w, check, 600) > 0
    _clean(check)
    assert check.grip.seen == check.tick, "the grip was not measured on every tick"


def test_two_groups_meeting_head_on_pass_each_other() -> None:
    n, ring = 2, _ring(2)
    a, b = (5.0, 10.0), (15.0, 10.0)
    holders = [(a[0], a[1] + ring), (a[0], a[1] - ring), (b[0], b[1] + ring), (b[0], b[1] - ring)]
    w = World(P, np.array(holders), [ObjectSpec(a, b, n), ObjectSpec(b, a, n)])
    for i in range(4):
        w.grasp(i, i // 2)
    check = watch(w)
    for _ in range(800):
        w.step(np.zeros((4, 2)))
        if (w.object_status == DELIVERED).all():
            break
    assert (w.object_status == DELIVERED).all()
    _clean(check)


def test_a_free_robot_ramming_a_group_barely_speeds_it_up() -> None:
    w, check = _scene((5.0, 10.0), (15.0, 10.0), 1, [0.0], free=[(3.5, 10.0)])
    drive = np.array([[0.0, 0.0], [P.speed, 0.0]])
    for _ in range(150):
        w.step(drive)  # robot 1 pushes the object from behind at top speed
    assert check.object_object.where == () or check.object_object.value <= P.impact_overlap
    assert w.object_positions[0, 0] > 5.0 + 100 * P.carry_speed * P.dt
    _clean(check)


def test_a_group_pressing_a_robot_against_the_wall_cannot_squeeze_it() -> None:
    # The group heads for a destination by the bottom wall; an idle robot lies in its way there.
    w, check = _scene((10.0, 6.0), (10.0, 1.0), 1, [90.0], free=[(10.0, 0.3)])
    _carry(w, check, 300)
    _clean(check)
    assert w.all_inside()


@pytest.mark.parametrize("dy", [0.0, -0.5])
def test_a_group_does_not_squeeze_a_robot_against_a_resting_object(dy: float) -> None:
    """An idle robot touches the left side of a resting object that lies across the group's
    way. Pushing the robot into it, the group met a light body between two that cannot yield:
    the solver let a holder stray from its place, the robot sink 8.6 cm into another and shoot
    out at 2.3 times its top speed (dy = -0.5); with dy = 0 the group stuck there. It must
    treat the robot as an obstacle instead and go round both."""
    r1 = P.object_radius(3)
    rest = ObjectSpec((9.0, 10.0), (2.0, 2.0), 3)
    free = (9.0 - r1 - P.robot_radius - 0.01, 10.0)
    w, check = _scene((5.0, 10.0 + dy), (15.0, 10.0 + dy), 2, [180.0, 90.0], [rest], [free])
    assert _carry(w, check, 600) > 0
    _clean(check)


def test_holders_of_a_resting_object_are_pinned_to_it() -> None:
    # Object needs 2, one holder: nothing moves; a free robot shoves the holder at top speed.
    w, check = _scene((5.0, 10.0), (15.0, 10.0), 2, [180.0], free=[(3.0, 10.0)])
    pinned = w.robot_positions[0].copy()
    for _ in range(100):
        w.step(np.array([[0.0, 0.0], [P.speed, 0.0]]))
    assert w.object_status[0] == AT_ORIGIN
    np.testing.assert_array_equal(w.object_positions[0], [5.0, 10.0])
    assert math.dist(w.robot_positions[0], pinned) <= P.grip_tolerance
    _clean(check)


def test_resting_objects_do_not_move_when_rammed() -> None:
    obj = ObjectSpec((5.0, 5.0), (9.0, 9.0), 1)
    w = World(P, np.array([[3.0, 5.0], [5.0, 3.0]]), [obj])
    check = watch(w)
    for _ in range(100):
        w.step(np.array([[P.speed, 0.0], [0.0, P.speed]]))
    np.testing.assert_array_equal(w.object_positions, [[5.0, 5.0]])
    _clean(check)


def test_release_part_way_leaves_the_object_resting_and_immovable() -> None:
    block = ObjectSpec((15.0, 15.0), (1.0, 1.0), 1)
    w, check = _scene((5.0, 10.0), (15.0, 10.0), 2, [90.0, 270.0], [block], free=[(3.0, 10.0)])
    for _ in range(20):
        w.step(np.zeros((3, 2)))
    assert w.object_status[0] == CARRIED
    w.release(1)
    here = w.object_positions[0].copy()
    for _ in range(100):
        w.step(np.array([[0.0, 0.0], [0.0, 0.0], [P.speed, 0.0]]))  # robot 2 rams it
    np.testing.assert_array_equal(w.object_positions[0], here)
    _clean(check)


@pytest.mark.parametrize("seed", range(3))
def test_random_groups_in_a_crowded_area_keep_every_tolerance(seed: int) -> None:
    """Several groups of every size cross a field of resting objects at once."""
    rng = np.random.default_rng(seed)
    specs: list[ObjectSpec] = []
    while len(specs) < 12:
        n = int(rng.integers(1, 4))
        r = P.object_radius(n) + 2 * P.robot_radius + 0.2
        lx, ly, dx, dy = rng.uniform(r, 20.0 - r, 4).tolist()
        loc, dst = (lx, ly), (dx, dy)
        if all(math.dist(loc, o.location) > r + 1.5 for o in specs):
            specs.append(ObjectSpec(loc, dst, n))
    starts, plan = [], []
    for j, o in enumerate(specs[:4]):  # the first four are carried, the rest rest
        for k in range(o.n_required):
            a = 2 * math.pi * k / o.n_required
            ring = _ring(o.n_required)
            starts.append((o.location[0] + ring * math.cos(a), o.location[1] + ring * math.sin(a)))
            plan.append(j)
    w = World(P, np.array(starts), specs)
    for i, j in enumerate(plan):
        w.grasp(i, j)
    check = watch(w)
    for _ in range(1500):
        w.step(np.zeros((w.n_robots, 2)))
        for j in w.delivered_this_step:
            for i in sorted(w.holders(j)):
                w.release(i)
    _clean(check)
    assert (w.object_status[:4] == DELIVERED).sum() >= 3


@pytest.mark.parametrize("depots", [False, True])
def test_no_object_rests_where_another_must_be_delivered(depots: bool) -> None:
    """A carried group cannot pass a resting object, so the generator keeps every destination
    the spacing of two locations (radii plus two robot diameters) from every other location."""
    p = PhysicsParams()
    starts = robot_starts(p, partition(6, p.area_width, p.area_height))
    gap = 4 * p.robot_radius
    for seed in range(10):
        objs = generate_objects(np.random.default_rng(seed), 12, 4, p, starts, depots=depots)
        for i, a in enumerate(objs):
            for k, b in enumerate(objs):
                if i != k:
                    need = p.object_radius(a.n_required) + p.object_radius(b.n_required) + gap
                    assert math.dist(a.destination, b.location) >= need


def test_a_group_walks_out_of_a_dead_end() -> None:
    # Three resting objects form a U open toward the group, the destination behind it: the
    # straight way leads into the pocket, and only following its boundary leads out and round.
    u = [((9.0, 10.0), 3), ((8.3, 11.2), 3), ((8.3, 8.8), 3), ((7.4, 11.6), 2), ((7.4, 8.4), 2)]
    others = [ObjectSpec(loc, (1.0, 1.0), n) for loc, n in u]
    w, check = _scene((5.0, 10.0), (13.0, 10.0), 1, [180.0], others)
    t = _carry(w, check, 1500)
    assert t > 0, "the group never got out of the pocket"
    for k, (loc, _) in enumerate(u):
        np.testing.assert_array_equal(w.object_positions[k + 1], loc)
    _clean(check)


def test_a_group_blocked_by_the_wall_and_an_object_goes_round_the_open_side() -> None:
    """Stress grid, N = 5, n_max = 5, seed 0: a group along the top wall, blocked by a resting
    object with no gap above it, followed the boundary with it on the right: back along the
    wall and round the whole area (1,100 ticks without getting closer). It takes the side
    that turns least from its heading, here below the object."""
    h = P.area_height
    ring = _ring(2)
    y = h - P.robot_radius - ring - 0.1  # the upper holder just clear of the top wall
    others = [ObjectSpec((9.0, h - P.object_radius(3) - 0.3), (1.0, 1.0), 3)]
    w, check = _scene((5.0, y), (13.0, y), 2, [90.0, 270.0], others)
    t = _carry(w, check, 1000)
    straight = 8.0 / (P.carry_speed * P.dt)  # ticks for the straight 8 m
    assert 0 < t < 1.6 * straight, t
    _clean(check)


def test_a_group_that_went_the_long_way_turns_back() -> None:
    """A wall of resting objects across the way, from the top wall down to y = 6.2, open only
    below. The group follows it up towards the top wall (it turns less that way); once DETOUR
    farther than where it was blocked it turns back and goes round the wall's lower end, not
    round the whole area (which it did before, down to the bottom wall: 1,479 ticks)."""
    h = P.area_height
    wall = [ObjectSpec((10.0, y), (1.0, 1.0), 3) for y in np.arange(h - 1.0, 6.0, -1.6)]
    w, check = _scene((5.0, 13.5), (15.0, 13.5), 1, [180.0], wall)
    ys = []
    for _ in range(3000):
        w.step(np.zeros((w.n_robots, 2)))
        ys.append(float(w.object_positions[0, 1]))
        if w.object_status[0] == DELIVERED:
            break
    assert w.object_status[0] == DELIVERED, "the group never got round the wall"
    top = ys.index(max(ys))
    assert max(ys) > 17.0 and min(ys[top:]) > 4.0  # up first, then round the lower end
    _clean(check)


def _body_position(w: World, obj: int) -> tuple[float, float]:
    """Where pymunk has the object now: the body itself, not the World's copy."""
    body = next(s.body for s, j in w.shape_object.items() if j == obj)
    return (body.position.x, body.position.y)


@pytest.mark.parametrize("stop", ["delivered", "released part-way"])
def test_an_object_that_stops_being_carried_stays_exactly_where_it_stopped(stop: str) -> None:
    """A free robot chases a front holder of a group of three on every tick, so the solver's last
    substep leaves a position correction on the object (Chipmunk's v_bias, ~1e-5 m here). Once
    the group stops (delivered, or one holder lets go) that correction must not carry the object
    on in the next tick: measured on the pymunk body, which the World's copy must agree with."""
    w, check = _scene((5.0, 5.0), (10.0, 5.0), 3, [90.0, 210.0, 330.0], free=[(3.4, 5.0)])
    v = np.zeros((4, 2))
    for t in range(1, 200):
        d = w.robot_positions[2] - w.robot_positions[3]
        v[3] = P.speed * d / np.hypot(*d)
        w.step(v)
        if w.object_status[0] == DELIVERED or (stop != "delivered" and t == 40):
            break
    here = _body_position(w, 0)
    if stop == "delivered":
        assert w.object_status[0] == DELIVERED
        for i in range(3):
            w.release(i)
    else:
        w.release(0)
        assert w.object_status[0] == AT_ORIGIN
    for _ in range(3):
        w.step(v)
        assert _body_position(w, 0) == here
        assert tuple(w.object_positions[0].tolist()) == here
    _clean(check)


def test_a_group_goes_straight_through_a_gap_narrower_than_two_clearances() -> None:
    """Stress grid, N = 7, n_max = 7, seed 92: a group of four bound for the top right corner,
    whose only way there was a corridor between a resting object and the right wall 9 cm wider
    than the group, followed the boundary of the corner's objects and walls, back and forth
    with the detour doubling, for 7,885 ticks: every stride into the corridor left a gap under
    CLEARANCE. The straight stride now needs only SQUEEZE. Here: the same corridor, the rest of
    the way closed by a row of resting objects with gaps narrower than the group."""
    w_area = P.area_width
    ring = _ring(4)
    x = w_area - ring - P.robot_radius - 0.05  # the right holder 5 cm off the right wall
    left = x - ring - P.robot_radius  # the left holder's far side
    r = P.object_radius(3)
    row = [ObjectSpec((left - 0.04 - r - 2.5 * k, 12.0), (1.0, 1.0), 3) for k in range(7)]
    w, check = _scene((x, 8.0), (x, 16.0), 4, [0.0, 90.0, 180.0, 270.0], row)
    t = _carry(w, check, 1500)
    assert t > 0, "the group never got through the corridor"
    assert t < 1.1 * (8.0 - P.delivery_tolerance) / (P.carry_speed * P.dt), t  # straight
    _clean(check)
