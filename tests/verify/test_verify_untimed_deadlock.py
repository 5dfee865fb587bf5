"""Issue 12: the untimed model's deadlocks at N = 3, two n = 2 objects in subarea 0, each found
by ``verify`` on the whole scene (too long for a test) and kept in ``docs/verify/``:

- ``hcp-untimed-deadlock-N3.md`` (``hcp`` before X22 and X23): robot 1 leaves its job (H18)
  after its helper, robot 2, has grasped, and the reject reaching the CARRYING helper is
  dropped. X22, X23 make the helper let go.
- ``hcp-untimed-deadlock-N3-sweep.md`` (``hcp`` with them, when a robot was at its resume point
  on arriving there): robot 1 leaves while robot 2 is on its way, and the reject reaches robot 2
  only after every sweep has ended over o1, which robot 2 still claimed. The behaviour
  ``to-resume`` now counts a robot at its resume point only once no other robot is committed
  to a job it owns, so robot 1 waits there for robot 2 to let go and then senses o1 again.

The oracle: the plainest model (no renaming of robots or objects, every blocked peer kept)
walked step by step along a document's table, each tick's rows matching exactly one
successor's rows, and a depth-first search of what can follow. (The timed models are clean on
this scene: ``test_hcp_verifies_clean_timed_on_the_readme_sizes[3-2-3]``, slow.)"""

from __future__ import annotations

from pathlib import Path

import pytest
from variants import WITHOUT_CARRY_REJECT

from protocols import load
from protocols.loader import shipped_dir
from protocols.verify.counterexample import Step, table
from protocols.verify.model import System
from protocols.verify.properties import done
from protocols.verify.world import Scene

DOCS = Path(__file__).resolve().parents[2] / "docs" / "verify"
DOC = DOCS / "hcp-untimed-deadlock-N3.md"
SWEEP_DOC = DOCS / "hcp-untimed-deadlock-N3-sweep.md"  # the one hcp with X22, X23 has
SCENE = Scene(3, (0, 0), (2, 2))
IDENTITY = (0, 1, 2)


def _ticks(doc: Path = DOC) -> list[tuple[int, list[str]]]:
    """The table's rows, grouped by tick (a step that fires two rules prints two rows)."""
    groups: dict[int, list[str]] = {}
    for line in doc.read_text(encoding="utf-8").splitlines():
        cells = line.split("|")
        if len(cells) > 2 and cells[1].strip().isdigit():
            groups.setdefault(int(cells[1]), []).append(line)
    return sorted(groups.items())


@pytest.fixture(scope="module")
def before(tmp_path_factory) -> Path:
    """hcp without X22 and X23, as a script file."""
    path = tmp_path_factory.mktemp("variant") / f"{WITHOUT_CARRY_REJECT.name}.ost"
    path.write_text(WITHOUT_CARRY_REJECT.text((shipped_dir() / "hcp.ost").read_text()))
    return path


def _plain(script: str | Path) -> System:
    """The model that renames neither robots nor objects and keeps every blocked peer."""
    return System(load(script), 3, symmetry="none", relevance=False, objects=False)


def _rows(tick: int, t) -> list[str]:
    return table(SCENE, [Step(tick, t, IDENTITY)], 1).splitlines()[4:]


def _walk(system: System, ticks: list[tuple[int, list[str]]]) -> tuple[object, int]:
    """Follow the table as far as the model allows: (the state reached, ticks followed)."""
    here = system.initial_canonical(SCENE, IDENTITY)
    for k, (tick, rows) in enumerate(ticks):
        match = [t for t in system.successors(here) if t.key != here and _rows(tick, t) == rows]
        if len(match) != 1:
            return here, k
        here = match[0].key
    return here, len(ticks)


def test_without_x22_x23_the_first_documented_run_still_deadlocks(before):
    # the table up to robot 1's arrival at its resume point (tick 44): robot 2 holds o1 and
    # never lets go, so robot 1 waits there for good
    ticks = _ticks()
    assert [t for t, _ in ticks] == list(range(1, 50))
    plain = _plain(before)
    end, followed = _walk(plain, ticks)
    assert followed == 44
    assert [t.label for t in plain.successors(end) if t.key != end] == []  # no step out
    robots = end[2]
    assert (robots[1][0], robots[2][0]) == ("RETURNING", "CARRYING")
    assert end[3] == (True, False)  # o1 is not delivered


def test_a_changed_row_is_no_run_of_the_model(before):
    # robot 1's blocked broadcast (tick 18) told as robot 0's: the walk stops there
    ticks = _ticks()
    tick, rows = ticks[17]
    ticks[17] = (tick, [r.replace("| 18 | 1 |", "| 18 | 0 |") for r in rows])
    assert _walk(_plain(before), ticks)[1] == 17


def test_without_x22_x23_no_state_after_the_dropped_reject_delivers_every_object(before):
    plain = _plain(before)
    here, followed = _walk(plain, _ticks()[:27])
    assert followed == 27
    assert not _delivers_all(plain, here)  # every state reachable from there searched


def test_in_hcp_the_carrying_helper_lets_go_and_every_object_can_still_be_delivered():
    ticks = _ticks()
    assert "R-reject from 1 reaches 2: no rule there, dropped" in ticks[26][1][0]
    plain = _plain("hcp")
    here, followed = _walk(plain, ticks)
    assert followed == 26  # the document's run, up to the reject reaching robot 2
    (reject,) = [t for t in plain.successors(here) if t.what[:3] == ("msg", 1, 2)]
    # X22: it lets go of o1 and turns back, where robot 0's queued help request (tick 7)
    # takes it (H3): it offers to help with o0
    assert [f.rule for f in reject.firings] == ["X22", "H3"]
    robot2 = reject.key[2][2]
    assert (robot2[0], robot2[2], robot2[5]) == ("R-REPLY", None, (0, 0))
    assert _delivers_all(plain, reject.key)


def test_in_hcp_the_robot_that_left_waits_at_its_resume_point_for_its_old_helper():
    # the second table: robot 1 arrives at its resume point (tick 42) while robot 2, whose
    # reject is on its way, still has robot 1's job o1; C-at-resume-point (tick 43) waits
    ticks = _ticks(SWEEP_DOC)
    assert [t for t, _ in ticks] == list(range(1, 52))
    assert "C-at-resume-point" in ticks[42][1][0] and "| 43 | 1 |" in ticks[42][1][0]
    plain = _plain("hcp")
    here, followed = _walk(plain, ticks)
    assert followed == 42
    robots = here[2]
    assert (robots[1][0], robots[1][10]) == ("RETURNING", True)  # arrived at the point
    assert (robots[2][0], robots[2][2]) == ("HELPING", (1, 1))  # o1, robot 1's job
    # what may happen: the reject reaches robot 2, or robot 2 reaches o1; robot 1 waits
    reject, arrive = plain.successors(here)
    assert reject.what == ("msg", 1, 2, ("reject", 1, 2, (1, 1), 0))
    assert arrive.what == ("arrive", 2)
    # after the reject the wait ends, and every object can still be delivered
    after = [t for t in plain.successors(reject.key) if t.what == ("cond", 1, "at-resume-point")]
    assert len(after) == 1
    assert _delivers_all(plain, reject.key)


def _delivers_all(system: System, start, limit: int = 200_000) -> bool:
    """Whether some state reachable from ``start`` has every object delivered: depth-first,
    the model's first successor first, until one is found or every reachable state is seen."""
    seen = {start}
    stack = [start]
    while stack:
        here = stack.pop()
        if done(here):
            return True
        nxt = [t.key for t in system.successors(here) if t.key not in seen]
        seen.update(nxt)
        stack += reversed(nxt)
        if len(seen) > limit:
            raise AssertionError(f"more than {limit} states reachable: search not finished")
    return False
