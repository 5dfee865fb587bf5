"""Issue 12: the untimed model's deadlock of ``hcp`` at N = 3, two n = 2 objects in subarea 0
(``docs/verify/hcp-untimed-deadlock-N3.md``, found by ``verify`` at depth 49 of a 22,000,001-
state exploration, too long for a test). The oracle: the plainest model (no renaming of robots
or objects, every blocked peer kept) walked step by step along the document's table, each
tick's rows matching exactly one successor's rows, ends in a state without a step out and not
every object delivered, and a table changed in one row is no run of it. (The timed models are
clean on this scene: ``test_hcp_verifies_clean_timed_on_the_readme_sizes[3-2-3]``, slow.)"""

from __future__ import annotations

from pathlib import Path

from protocols import load
from protocols.verify.counterexample import Step, table
from protocols.verify.model import System
from protocols.verify.properties import done
from protocols.verify.world import Scene

DOC = Path(__file__).resolve().parents[2] / "docs" / "verify" / "hcp-untimed-deadlock-N3.md"
SCENE = Scene(3, (0, 0), (2, 2))
IDENTITY = (0, 1, 2)


def _ticks() -> list[tuple[int, list[str]]]:
    """The table's rows, grouped by tick (a step that fires two rules prints two rows)."""
    groups: dict[int, list[str]] = {}
    for line in DOC.read_text(encoding="utf-8").splitlines():
        cells = line.split("|")
        if len(cells) > 2 and cells[1].strip().isdigit():
            groups.setdefault(int(cells[1]), []).append(line)
    return sorted(groups.items())


def _plain() -> System:
    """The model that renames neither robots nor objects and keeps every blocked peer."""
    return System(load("hcp"), 3, symmetry="none", relevance=False, objects=False)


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


def test_the_documented_untimed_deadlock_is_a_run_of_the_plain_model():
    ticks = _ticks()
    assert [t for t, _ in ticks] == list(range(1, 50))
    plain = _plain()
    end, followed = _walk(plain, ticks)
    assert followed == 49
    assert [t.label for t in plain.successors(end) if t.key != end] == []  # no step out
    assert not done(end)  # o1 is not delivered


def test_a_changed_row_is_no_run_of_the_model():
    # robot 1's blocked broadcast (tick 18) told as robot 0's: the walk stops there
    ticks = _ticks()
    tick, rows = ticks[17]
    ticks[17] = (tick, [r.replace("| 18 | 1 |", "| 18 | 0 |") for r in rows])
    assert _walk(_plain(), ticks)[1] == 17
