"""Issue 12: the untimed model's deadlock at N = 3, two n = 2 objects in subarea 0
(``docs/verify/hcp-untimed-deadlock-N3.md``, found by ``verify`` at depth 49 of a 22,000,001-
state exploration of ``hcp`` before X22 and X23, too long for a test). The oracle: the plainest
model (no renaming of robots or objects, every blocked peer kept) walked step by step along the
document's table, each tick's rows matching exactly one successor's rows. In hcp without X22,
X23 (``variants.WITHOUT_CARRY_REJECT``) the walk ends in a state without a step out and not
every object delivered, and a table changed in one row is no run of it. In ``hcp`` the walk
parts from the table where the reject reaches the carrying helper: X22 lets go there, and every
object can still be delivered from the state it leads to. ``hcp`` deadlocks on the scene all the
same, later (``docs/verify/hcp-untimed-deadlock-N3-sweep.md``, the whole scene: 27,126,568
states): that table is a run of the plain model of ``hcp`` to a state without a step out. (The
timed models are clean on this scene: ``test_hcp_verifies_clean_timed_on_the_readme_sizes
[3-2-3]``, slow.)"""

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


def test_the_documented_untimed_deadlock_is_a_run_of_hcp_without_x22_x23(before):
    ticks = _ticks()
    assert [t for t, _ in ticks] == list(range(1, 50))
    plain = _plain(before)
    end, followed = _walk(plain, ticks)
    assert followed == 49
    assert [t.label for t in plain.successors(end) if t.key != end] == []  # no step out
    assert not done(end)  # o1 is not delivered


def test_a_changed_row_is_no_run_of_the_model(before):
    # robot 1's blocked broadcast (tick 18) told as robot 0's: the walk stops there
    ticks = _ticks()
    tick, rows = ticks[17]
    ticks[17] = (tick, [r.replace("| 18 | 1 |", "| 18 | 0 |") for r in rows])
    assert _walk(_plain(before), ticks)[1] == 17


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


def test_the_documented_deadlock_of_hcp_is_a_run_of_the_plain_model():
    # robot 1 leaves o1 while its helper is on its way; the reject reaches the helper only
    # after both other sweeps have ended, so nobody senses o1 again
    ticks = _ticks(SWEEP_DOC)
    assert [t for t, _ in ticks] == list(range(1, 52))
    plain = _plain("hcp")
    end, followed = _walk(plain, ticks)
    assert followed == 51
    assert [t.label for t in plain.successors(end) if t.key != end] == []  # no step out
    assert end[3] == (True, False)  # o0 delivered, o1 not
    assert [rk[0] for rk in end[2]] == ["IDLE"] * 3

    # with robot 2's reject arriving before robot 1 ends its sweep (ticks 44 and 45 swapped),
    # o1 lies again and robot 1, which gave it up, cannot end its sweep: the walk stops there
    def retick(rows: list[str], tick: int) -> list[str]:
        return [r.replace(r.split("|")[1], f" {tick} ", 1) for r in rows]

    swapped = [(44, retick(ticks[44][1], 44)), (45, retick(ticks[43][1], 45))]
    assert _walk(plain, ticks[:43] + swapped + ticks[45:])[1] == 44


def test_without_x22_x23_no_state_after_the_dropped_reject_delivers_every_object(before):
    plain = _plain(before)
    here, followed = _walk(plain, _ticks()[:27])
    assert followed == 27
    assert not _delivers_all(plain, here)  # every state reachable from there searched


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
