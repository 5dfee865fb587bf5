"""Places of a group chosen by what is reachable (ost_env.modules.approach), and the protocol's
answer for a helper that cannot arrive (C-approach-failed, rules X13-X16)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ost_env import ost_v0
from ost_env.config import OSTConfig
from ost_env.modules.approach import ARC, MAX_REPICKS, PATIENCE, Approach
from ost_env.world.generator import ObjectSpec
from ost_env.world.physics import DELIVERED, World

CENTRE = (10.0, 10.0)


def world(robots, objects=((CENTRE, 3),)):
    params = OSTConfig(n_robots=max(3, len(robots)), n_max=3).physics
    specs = [ObjectSpec(tuple(map(float, at)), (float(at[0]), 18.0), n) for at, n in objects]
    return World(params, np.array(robots, dtype=np.float64), specs)


def bearing(point, centre=CENTRE):
    return math.atan2(point[1] - centre[1], point[0] - centre[0])


def gap(a, b):
    return abs(math.atan2(math.sin(a - b), math.cos(a - b)))


def ring(w, obj=0):
    return float(w.object_radii[obj]) + w.params.robot_radius + 0.05


def test_each_robot_takes_the_free_place_on_its_own_side():
    # Owner east of the object, helpers south-west and north-west: the ring is oriented by the
    # owner, and each helper's place is the free slot at the least angle from its bearing.
    w = world([(11.5, 10.0), (9.0, 8.6), (8.7, 11.0)])
    a = Approach(w)
    places = [a.goal(r, 0, 3) for r in range(3)]
    taken: list[float] = []
    for robot, place in enumerate(places):
        assert math.hypot(place[0] - CENTRE[0], place[1] - CENTRE[1]) == pytest.approx(ring(w))
        slots = [bearing(places[0]) + 2 * math.pi * k / 3 for k in range(3)]
        free = [s for s in slots if all(gap(s, t) > 1e-9 for t in taken)]
        own = bearing(w.robot_positions[robot])
        assert gap(bearing(place), own) == pytest.approx(min(gap(s, own) for s in free))
        taken.append(bearing(place))
    assert gap(bearing(places[0]), 0.0) < 1e-9  # the owner's place faces where it came from


def test_a_robot_on_the_wrong_side_goes_round_outside_the_others():
    w = world([(10.9, 10.0), (11.8, 10.4), (9.0, 10.0)])
    a = Approach(w)
    a.goal(0, 0, 3)
    a.goal(2, 0, 3)  # the west robot takes a west slot first; robot 1, east, gets the other
    target = a.goal(1, 0, 3)
    r = w.params.robot_radius
    dist = math.hypot(target[0] - CENTRE[0], target[1] - CENTRE[1])
    assert dist > ring(w) + 2 * r  # outside robots standing at their places
    turned = gap(bearing(target), bearing(w.robot_positions[1]))
    assert 0 < turned <= ARC + 1e-9


def test_no_place_inside_another_object_or_a_wall():
    # The owner comes from -30 degrees: a ring oriented exactly by it puts a place at 90
    # degrees, inside a second object; the ring is turned so that no place is.
    objects = (((10.0, 10.0), 3), ((10.0, 11.3), 1))
    owner = (10.0 + 1.5 * math.cos(-math.pi / 6), 10.0 + 1.5 * math.sin(-math.pi / 6))
    w = world([owner, (10.0, 8.0), (8.0, 10.0)], objects)
    r = w.params.robot_radius
    clear = float(w.object_radii[1]) + r

    def inside(angle):
        x, y = CENTRE[0] + ring(w) * math.cos(angle), CENTRE[1] + ring(w) * math.sin(angle)
        return math.hypot(x - 10.0, y - 11.3) < clear

    assert inside(-math.pi / 6 + 2 * math.pi / 3)  # the naive ring's place at 90 degrees
    a = Approach(w)
    for robot in range(3):
        a.goal(robot, 0, 3)
    assert sorted(a._claims[0].values()) == [0, 1, 2]
    assert not any(inside(a._base[0] + 2 * math.pi * k / 3) for k in range(3))
    # The wall: an object by the left wall, the owner coming from 60 degrees; a ring oriented
    # exactly by it would put a place at 180 degrees, closer to the wall than a robot's radius.
    w = world(
        [(0.9 + 0.75, 10.0 + 1.5 * math.sin(math.pi / 3)), (2.0, 8.5), (2.0, 11.5)],
        (((0.9, 10.0), 3),),
    )
    assert 0.9 - ring(w) < r
    a = Approach(w)
    for robot in range(3):
        a.goal(robot, 0, 3)
    for k in range(3):
        assert 0.9 + ring(w) * math.cos(a._base[0] + 2 * math.pi * k / 3) >= r


def test_no_headway_changes_place_then_fails():
    w = world([(11.5, 10.0), (13.0, 13.0)])  # the robots never move: no headway at all
    a = Approach(w)
    a.goal(0, 0, 3)
    seen, failed_at = [], None
    limit = (MAX_REPICKS + 1) * (PATIENCE + 1)
    for tick in range(limit + 1):
        a.goal(1, 0, 3)
        seen.append(a._claims[0][1])
        if a.failed[1] and failed_at is None:
            failed_at = tick
    # PATIENCE ticks without headway per place, each place's first tick setting its best.
    assert failed_at is not None and (MAX_REPICKS + 1) * PATIENCE <= failed_at <= limit
    changes = [t for t in range(1, len(seen)) if seen[t] != seen[t - 1]]
    # The first place's best is set on tick 0, every later one's on the tick after the change;
    # once both free slots were tried, the third change keeps the nearer one.
    assert changes == [PATIENCE, 2 * PATIENCE + 1] and a._repicks[1] == MAX_REPICKS == 3
    assert set(seen) == {1, 2}  # the two free slots, never the owner's
    a.release(1)
    assert not a.failed[1] and 1 not in a._claims.get(0, {})


@pytest.mark.parametrize(("robot_at", "expected"), [((12.0, 11.0), 0.0), ((8.0, 9.5), math.pi)])
def test_two_holders_stand_in_line_with_the_way_to_the_destination(robot_at, expected):
    # Object needing 2 at the centre, bound due east: the ring is oriented by the east-west
    # line, at the end nearer the first robot, wherever that robot comes from.
    params = OSTConfig(n_robots=2, n_max=2).physics
    w = World(params, np.array([robot_at, (3.0, 3.0)]), [ObjectSpec(CENTRE, (18.0, 10.0), 2)])
    a = Approach(w)
    a.goal(0, 0, 2)
    assert gap(a._base[0], expected) < 1e-9
    assert sorted(gap(a._base[0] + math.pi * k, 0.0) for k in range(2)) == pytest.approx(
        [0.0, math.pi]
    )


def test_a_robot_at_the_object_beside_its_slot_takes_the_slot_it_stands_at():
    # Robot 1 claims the slot at 120 degrees but touches the object at 240 degrees, where robot
    # 2's slot is; robot 2 is still far off. Robot 1 stands where it is (slot 2) and robot 2
    # gets the slot robot 1 left, with its headway started afresh.
    w = world([(11.5, 10.0), (15.0, 15.0), (5.0, 5.0)])
    a = Approach(w)
    for robot in range(3):
        a.goal(robot, 0, 3)
    claims = dict(a._claims[0])
    assert claims[0] == 0 and {claims[1], claims[2]} == {1, 2}
    stand = a._base[0] + 2 * math.pi * claims[2] / 3
    d = float(w.object_radii[0]) + w.params.robot_radius + 0.01
    w._rob_pos[1] = (CENTRE[0] + d * math.cos(stand), CENTRE[1] + d * math.sin(stand))
    assert w.can_grasp(1, 0) and not w.can_grasp(2, 0)
    old = claims[1]
    place = a.goal(1, 0, 3)
    assert a._claims[0] == {0: 0, 1: claims[2], 2: old}
    assert gap(bearing(place), stand) < 1e-9  # its goal is the place it stands at
    # A claimant that is at the object itself keeps its slot.
    w._rob_pos[2] = (CENTRE[0] + d * math.cos(stand + 0.3), CENTRE[1] + d * math.sin(stand + 0.3))
    a._claims[0] = {0: 0, 1: old, 2: claims[2]}
    w._rob_pos[1] = (CENTRE[0] + d * math.cos(stand - 0.3), CENTRE[1] + d * math.sin(stand - 0.3))
    assert w.can_grasp(1, 0) and w.can_grasp(2, 0)
    a.goal(1, 0, 3)
    assert a._claims[0] == {0: 0, 1: old, 2: claims[2]}


def test_a_robot_standing_in_anothers_place_does_not_keep_the_group_from_forming():
    """Stress grid, N = 8, n_max = 8, seed 8: robot 6 pressed against object 3 at robot 4's
    place, so robot 4 never arrived, withdrew and came back 76 times until truncation (4 of 8
    delivered in 10,000 ticks) before the arrival rule."""
    env = ost_v0.parallel_env(n_robots=8, n_max=8)
    record = run(env, 8)
    assert record["completed"] and record["stalls"] == 0 and record["ticks"] < 3000


def run(env, seed):
    env.reset(seed=seed)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    return env.episode_record()


@pytest.mark.parametrize(("seed", "kwargs"), [(6094, {})])
def test_wedged_helper_repros_complete_without_a_stall(seed, kwargs):
    """Issue 8: a helper wedged short of its fixed place, the owner cycling WAITING/BLOCKED
    until truncation (a stall of 9,261 ticks before the approach chose places)."""
    env = ost_v0.parallel_env(**kwargs)
    record = run(env, seed)
    assert record["completed"] and record["stalls"] == 0


def test_a_helper_that_cannot_arrive_withdraws_and_the_owner_asks_again():
    env = ost_v0.parallel_env()
    env.reset(seed=0)
    while True:
        env.step({a: 0 for a in env.agents})
        helpers = [r for r, a in enumerate(env.robots) if a.state.name == "HELPING"]
        if helpers and not env.motion.approach.failed.any():
            helper = helpers[0]
            job = env.robots[helper].memory.job
            owner = env.robots[job.owner]
            if helper in owner.memory.partners and owner.state.name == "WAITING":
                break
        assert env.agents, "no helper in an owner's group before the episode ended"
    env.motion.approach.failed[helper] = True  # as after (MAX_REPICKS + 1) * PATIENCE ticks
    env.step({a: 0 for a in env.agents})
    agent = env.robots[helper]
    assert agent.state.name in ("RETURNING", "I-RETURNING") and agent.memory.job is None
    sent = [(m.kind, m.sender, m.receiver) for m in env.channel.in_flight]
    assert ("withdraw", helper, job.owner) in sent
    env.step({a: 0 for a in env.agents})
    assert helper not in owner.memory.partners and owner.state.name == "WAITING"
    assert any(m.kind == "help" and m.sender == job.owner for m in env.channel.in_flight)
    assert not env.motion.approach.failed[helper]  # its claim was freed with its job


def test_without_headway_going_round_turns_to_the_long_way_first():
    # Robot 1 just east of the object; the owner (north) and robot 2 (south-east) have taken
    # the places at 90 and -30 degrees, so its own is at 210: it goes round the short way
    # (clockwise, past robot 2); with no headway it turns to the long way, same place.
    w = world([(10.0, 11.5), (11.3, 10.0), (10.8, 9.0)])
    a = Approach(w)
    a.goal(0, 0, 3)
    a.goal(2, 0, 3)
    first = a.goal(1, 0, 3)
    slot = a._claims[0][1]
    for _ in range(PATIENCE):
        a.goal(1, 0, 3)
    turned = a.goal(1, 0, 3)
    assert slot == 1 and a._claims[0][1] == slot  # the same place, the other way round
    side = bearing(w.robot_positions[1])
    assert math.sin(bearing(first) - side) * math.sin(bearing(turned) - side) < 0


@pytest.mark.parametrize("seed", range(3))
def test_a_place_is_blocked_exactly_where_a_wall_or_another_live_object_overlaps_it(seed):
    """Approach._blocked against the geometry itself, over every object: random places round
    object 0 among 30 others, a third of them delivered (no longer in the way)."""
    rng = np.random.default_rng(seed)
    places, sizes = rng.uniform(1.5, 18.5, (30, 2)).tolist(), rng.integers(1, 4, 30).tolist()
    objects = [(CENTRE, 3)] + [(tuple(xy), n) for xy, n in zip(places, sizes, strict=True)]
    w = world([(1.0, 1.0), (19.0, 1.0), (1.0, 19.0)], objects)
    for j in rng.choice(np.arange(1, 31), 10, replace=False).tolist():
        w._status[j] = DELIVERED  # white-box: delivered, as if carried home
    approach = Approach(w)
    r, p = w.params.robot_radius, w.params
    blocked = 0
    angles, reaches = rng.uniform(-math.pi, math.pi, 400), rng.uniform(0.5, 9.0, 400)
    for angle, reach in zip(angles.tolist(), reaches.tolist(), strict=True):
        x, y = CENTRE[0] + reach * math.cos(angle), CENTRE[1] + reach * math.sin(angle)
        want = not (r <= x <= p.area_width - r and r <= y <= p.area_height - r) or any(
            w.object_status[j] != DELIVERED
            and math.hypot(x - w.object_positions[j, 0], y - w.object_positions[j, 1])
            < w.object_radii[j] + r
            for j in range(1, len(objects))
        )
        assert approach._blocked(0, float(angle), float(reach)) == int(want)
        blocked += want
    assert 20 < blocked < 380  # both answers are exercised
