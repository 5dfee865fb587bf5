"""The object a robot gives up (H18: a BLOCKED requester accepted as a helper leaves its own
object lying where it sensed it) is one it senses again when it resumes its sweep there: the
model does not let it finish its sweep while that object lies. Without this fact, the timed
variant reported a deadlock at N = 3 (an n = 2 and an n = 3 object in subarea 0) in which the
finder of the n = 3 object gave it up and later finished its sweep past it; the env replay of
that trace does not end that way (robot 2 keeps o1, its helpers on their way)."""

from __future__ import annotations

from pathlib import Path

import pytest

from protocols import load
from protocols.verify.model import System
from protocols.verify.run import verify
from protocols.verify.step import R_LEFT, R_STATE, left_after

SYSTEM = System(load("hcp"), 3)
WAIT_FROM_ENTRY = Path(__file__).resolve().parent / "fixtures" / "hcp-wait-from-entry.ost"


def robot(state, job=None, rank=0, swept=False, left=None, partners=()):
    # (state, deferred, job, slot, partners, offered, blocked, replied, rank, swept, arrived,
    # left)
    return (state, (), job, 0, tuple(partners), None, (), (), rank, swept, False, left)


def test_an_owner_leaving_its_job_before_carrying_gives_its_object_up():
    assert left_after("to-job", 0, (1, 0), None, (0, 2)) == 1  # BLOCKED -> HELPING robot 2
    assert left_after("to-job", 0, (1, 0), None, None) == 1
    assert left_after("carry", 0, (1, 0), None, None) is None  # delivered, not given up
    assert left_after("to-job", 0, (1, 2), None, None) is None  # a helper's job: not its find
    assert left_after("to-job", 0, (1, 0), None, (1, 0)) is None  # kept
    assert left_after("sweep", 0, None, 1, (1, 0)) is None  # found again
    assert left_after("sweep", 0, None, 1, (2, 0)) == 1  # another find: still lying there


def test_h18_in_the_engine_records_the_object_given_up():
    blocked = robot("BLOCKED", (1, 0), rank=0)
    accept = ("accept", 2, 0, (0, 2), 1)
    (out,) = SYSTEM.stepper.step((2, 3), (0, 1, 2), 0, blocked, ("msg", accept))
    assert out.robot_key[R_STATE] == "HELPING"
    assert out.robot_key[R_LEFT] == 1


def _ops(robots, delivered=(False, False)):
    key = ((0, 0), (2, 3), tuple(robots), delivered, (), ((),) * 3)
    return [op[2] for op in SYSTEM.enabled(key) if op[1] == 1]


def test_a_robot_does_not_finish_its_sweep_past_the_object_it_gave_up():
    others = [robot("IDLE", rank=0), robot("IDLE", rank=2)]
    searching = robot("SEARCHING", rank=1, left=1)
    ops = _ops([others[0], searching, others[1]])
    assert ("sense", 1, 1) in ops and ("swept", 1) not in ops
    # nothing given up: it may finish (o1 lies in subarea 0, not its own)
    ops = _ops([others[0], robot("SEARCHING", rank=1), others[1]])
    assert ("swept", 1) in ops
    # the object claimed by another robot: not lying, so it may finish
    owner = robot("WAITING", (1, 0), rank=0)
    ops = _ops([owner, searching, others[1]])
    assert ("swept", 1) in ops and ("sense", 1, 1) not in ops


def test_delivery_ends_the_fact():
    carriers = [robot("CARRYING", (1, 0), 0), robot("SEARCHING", rank=1, left=1)]
    carriers.append(robot("CARRYING", (1, 0), 2))
    key = ((0, 0), (2, 2), tuple(carriers), (False, False), (), ((),) * 3)
    (t,) = SYSTEM.run(key, (("transport", 1), -1, ("deliver-o", 1)))
    assert t.key[3] == (False, True)
    assert t.key[2][1][R_LEFT] is None


@pytest.mark.slow
def test_the_timed_scene_that_deadlocked_is_free_of_deadlock():
    # the script that showed the gap (hcp before its H12 re-entered WAITING and X17): no
    # deadlock now, only its early broadcasts; hcp: nothing
    old = verify(load(WAIT_FROM_ENTRY), 3, 2, 3, timed={}, scene=[(0, 2), (0, 3)])
    assert {f.prop for f in old.findings} == {"early-blocked"}
    v = verify(load("hcp"), 3, 2, 3, timed={}, scene=[(0, 2), (0, 3)])
    assert v.findings == [] and not v.incomplete
