"""The invariant checker itself: it sees a delivered object that moves by any amount, or stops
being delivered, and is silent on the same scene left alone."""

from __future__ import annotations

import numpy as np
import pytest

from ost_env.invariants import watch
from ost_env.world import AT_ORIGIN, DELIVERED, ObjectSpec, PhysicsParams, World

P = PhysicsParams()


def _delivered() -> World:
    """One object carried by one robot from (5, 5) to (6, 5), delivered and let go."""
    ring = P.object_radius(1) + P.robot_radius
    w = World(P, np.array([[5.0 - ring, 5.0]]), [ObjectSpec((5.0, 5.0), (6.0, 5.0), 1)])
    w.grasp(0, 0)
    for _ in range(100):
        w.step(np.zeros((1, 2)))
        if w.object_status[0] == DELIVERED:
            break
    assert w.object_status[0] == DELIVERED
    w.release(0)
    return w


@pytest.mark.parametrize("tamper", [None, "nudge", "undeliver"])
def test_a_delivered_object_may_neither_move_nor_leave_delivery(tamper: str | None) -> None:
    w = _delivered()
    check = watch(w)
    w.step(np.zeros((1, 2)))
    if tamper == "nudge":  # a command row of 1e-6 m/s: it drifts far below any tolerance but 0
        w._cmd_rows[w.n_robots] = (1e-6, 0.0)
    elif tamper == "undeliver":
        w._status[0] = AT_ORIGIN  # what no World operation does
    w.step(np.zeros((1, 2)))
    counts = check.counts()
    assert counts["delivered_moved"] == (tamper == "nudge")
    assert counts["undelivered"] == (tamper == "undeliver")
    assert sum(counts.values()) == (tamper is not None)
