"""The decisions that rank by distance list, as ``alternatives``, every choice some placement of
the robots and objects gives: the verifier, whose world has no geometry, branches over them.
Oracle: the decision's own ``choose`` over its ``options`` on many random placements."""

from __future__ import annotations

import itertools
from types import SimpleNamespace

import numpy as np

from protocols import load
from protocols.agent import Agent
from protocols.messages import Job, Message
from protocols.model import Event, EventKind
from protocols.strategies import DecisionContext, OfferHelp, SelectPartner, by_index
from protocols.verify.step import Stepper


def _ctx(agent, here, trigger, batch):
    host = SimpleNamespace(position=lambda robot: here)
    return DecisionContext(agent, host, Event(EventKind.RECEIVED, trigger.kind), trigger, None,
                           batch, by_index, lambda m: None, lambda m: None)  # fmt: skip


def _chosen_by_geometry(decision, make, key, placements=400):
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(placements):
        ctx = make(rng)
        options = decision.options(ctx)
        seen.add(key(options, decision.choose(ctx, options)))
    return seen


def test_offer_help_may_answer_any_requester():
    decision = OfferHelp()
    agent = Agent(0, load("hcp").default)

    def make(rng):
        jobs = [Job(o, tuple(rng.uniform(0, 20, 2)), 2, o + 1, 0) for o in range(3)]
        msgs = [Message(i, "help", j.owner, 0, 0, j, j.location) for i, j in enumerate(jobs)]
        # a repeated request from robot 1 about the same object: never a choice of its own
        msgs.append(Message(9, "help", 1, 0, 5, jobs[0], jobs[0].location))
        return _ctx(agent, tuple(rng.uniform(0, 20, 2)), msgs[0], msgs[1:])

    def answered(options, choice):
        return options[choice].job.object_id, options[choice].id

    by_geometry = _chosen_by_geometry(decision, make, answered)
    ctx = make(np.random.default_rng(1))
    options = decision.options(ctx)
    listed = {answered(options, c) for c in decision.alternatives(ctx, options)}
    assert by_geometry == listed == {(0, 0), (1, 1), (2, 2)}


def test_select_partner_may_take_any_of_the_replies():
    decision = SelectPartner()
    agent = Agent(0, load("hcp").default)
    job = Job(0, (10.0, 10.0), 3, 0, 0)
    agent.memory.job = job

    def make(rng):
        msgs = [Message(i, "reply", s, 0, 0, job, tuple(rng.uniform(0, 20, 2)))
                for i, s in enumerate((1, 2, 3))]  # fmt: skip
        return _ctx(agent, job.location, msgs[0], msgs[1:])

    def accepted(options, choice):
        return frozenset(options[i].sender for i in choice)

    by_geometry = _chosen_by_geometry(decision, make, accepted)
    ctx = make(np.random.default_rng(1))
    options = decision.options(ctx)
    listed = {accepted(options, c) for c in decision.alternatives(ctx, options)}
    expected = {frozenset(c) for c in itertools.combinations((1, 2, 3), 2)}  # n - 1 = 2 of 3
    assert by_geometry == listed == expected


def test_the_verifier_takes_each_alternative():
    # robot 0 in RETURNING holds two deferred help requests about different objects: the
    # deferred ones are flushed on entering a state that takes them; here the trigger and one
    # deferred request give M-offer-help two requesters, and the stepper gives both outcomes
    stepper = Stepper(load("hcp").default, 3)
    deferred = (("help", 2, 0, (1, 2), 0),)
    rk = ("RETURNING", deferred, None, 0, (), None, (), (), 0, False, False, None)
    outcomes = stepper.step((2, 2), (0, 1, 2), 0, rk, ("msg", ("help", 1, 0, (0, 1), 0)))
    answered = sorted(o.sent[0][2] for o in outcomes)
    assert answered == [1, 2]
    assert all(o.robot_key[0] == "R-REPLY" for o in outcomes)
