"""The guard that reads the world beyond a robot's own state (``not-waiting-at-job``): the
verifier passes the fact into each step, so one robot key with the fact true and false are
two situations, and the model reads it off the whole state (who has arrived at the object)."""

from __future__ import annotations

from protocols import load
from protocols.verify.model import System
from protocols.verify.step import Stepper

# robot 1 HELPING robot 0 with o0 (n = 2), arrived at o0; an isblocked from robot 2 reaches it
HELPER = ("HELPING", (), (0, 0), 1, (), None, (), (), 1, False, True, None)
ISBLOCKED = ("msg", ("isblocked", 2, 1, None, 0))


def test_a_helper_answers_isblocked_unless_it_waits_at_an_incomplete_group():
    stepper = Stepper(load("hcp").default, 3)
    assert stepper.reads_waiting
    (answered,) = stepper.step((2,), (0, 1, 2), 1, HELPER, ISBLOCKED, waiting=False)
    assert [f.rule for f in answered.firings] == ["X18"]
    assert answered.sent == (("notblocked", 1, 2, None, 0),)
    (silent,) = stepper.step((2,), (0, 1, 2), 1, HELPER, ISBLOCKED, waiting=True)
    assert silent.firings == () and silent.sent == () and silent.fate == "dropped"


def test_the_model_says_a_helper_waits_only_at_an_incomplete_group():
    system = System(load("hcp"), 3)
    owner = ("WAITING", (), (0, 0), 1, (1,), None, (), (), 0, False, False, None)
    idle = ("SEARCHING", (), None, 0, (), None, (), (), 2, False, False, None)
    homes, needs, delivered = (0,), (2,), (False,)

    def waiting(robots):
        key = (homes, needs, robots, delivered, (), ())
        return system.waiting(key, system.infos(key), 1)

    assert waiting((owner, HELPER, idle))  # the owner is on its way: 1 of 2 at o0
    arrived_owner = (*owner[:10], True, owner[11])
    assert not waiting((arrived_owner, HELPER, idle))  # both there: the group is complete
    on_its_way = (*HELPER[:10], False, HELPER[11])
    assert not waiting((owner, on_its_way, idle))  # not there yet
    assert not waiting((owner, idle, idle))  # not committed at all
    # a script with no guard reading the fact never has it (one memo entry per step)
    assert not System(load("hcp-literal"), 3).stepper.reads_waiting
