"""The safety property, on states written here: each violation is found, and a group whose
object is delivered no longer counts (N = 3, M = 2 found that state: robot 1 left robot 0's
delivered object, replied to robot 2 and was accepted while robot 0, not yet through its
C-delivered, still listed it)."""

from __future__ import annotations

from protocols import load
from protocols.verify.explore import Graph
from protocols.verify.model import System
from protocols.verify.properties import check

BEHAVIOUR = System(load("hcp"), 3).behaviour


def robot(state, job=None, partners=(), rank=0):
    # (state, deferred, job, slot, partners, offered, blocked, replied, rank, swept, arrived,
    # left)
    return (state, (), job, 0, tuple(partners), None, (), (), rank, False, False, None)


def safety(robots, needs=(2, 2), delivered=(False, False)):
    g = Graph()
    key = ((0, 0), needs, tuple(robots), delivered, (), ((),) * len(robots))
    g.add(key, None)
    g.expand(0, [])
    return [f.message for f in check(g, BEHAVIOUR) if f.prop == "safety"]


def test_a_robot_in_two_live_groups_is_unsafe():
    robots = [
        robot("WAITING", (0, 0), [1], 0),
        robot("HELPING", (1, 2), [], 1),
        robot("WAITING", (1, 2), [1], 2),
    ]
    assert safety(robots) == ["robot 1 is a partner of 0 and 2"]


def test_the_partners_of_a_delivered_object_are_history():
    # the state the verifier reached: o0 delivered, robot 0 still CARRYING with its list
    robots = [
        robot("CARRYING", (0, 0), [1], 0),
        robot("HELPING", (1, 2), [], 1),
        robot("WAITING", (1, 2), [1], 2),
    ]
    assert safety(robots, delivered=(True, False)) == []


def test_too_many_partners_and_too_many_committed_are_unsafe():
    robots = [
        robot("WAITING", (0, 0), [1, 2], 0),
        robot("HELPING", (0, 0), [], 1),
        robot("SEARCHING", rank=2),
    ]
    assert safety(robots) == ["robot 0 accepted more partners than o0 needs"]
    robots = [
        robot("WAITING", (0, 0), [], 0),
        robot("HELPING", (0, 0), [], 1),
        robot("HELPING", (0, 0), [], 2),
    ]
    assert safety(robots) == ["3 robots committed to o0, which needs 2"]
    # standing in a reply state is not a commitment
    robots[2] = robot("S-REPLY", None, [], 2)
    assert safety(robots) == []
