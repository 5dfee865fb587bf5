"""The known-bad fixtures are the shipped ``hcp`` with one stated edit each.

A variant that differs from ``hcp`` in more than its stated edit proves nothing about the rule it
removes: the counterexample could come from a rule ``hcp`` has since gained or changed. Each
fixture below is rebuilt from ``protocols/scripts/hcp.ost`` and compared with the file; when
``hcp`` changes, regenerate them with ``UPDATE_FIXTURES=1 .venv/bin/python -m pytest
tests/verify/test_verify_fixtures.py`` and rerun their counterexample tests (and the README's
rows for them, ``benchmarks/verify_table.py``).
"""

import os
from pathlib import Path

import pytest
from variants import Variant

from protocols import load
from protocols.loader import shipped_dir

FIXTURES = Path(__file__).resolve().parent / "fixtures"
VARIANTS = (
    Variant(
        "hcp-no-late-reject",
        "hcp without X10: a late reply is dropped, its sender waits forever",
        (
            "Test fixture (issue 12): hcp with rule X10 removed and nothing else changed, a",
            "known-bad variant the verifier must reject: a reply that reaches a requester no",
            "longer WAITING is dropped (defect 2 of ../shared/notes/protocol.md), and the robot",
            "that sent it stands in its reply state forever. Generated from hcp.ost by",
            "tests/verify/test_verify_fixtures.py.",
        ),
        (
            (
                "  X10: (~{WAITING, BLOCKED}, R-reply, S-reject, -)"
                "           # ours: reject late replies\n",
                "",
            ),
        ),
        frozenset({"X10"}),
    ),
    Variant(
        "hcp-early-blocked",
        "hcp whose H13 broadcasts blocked without asking isblocked",
        (
            "Test fixture (issue 12): hcp whose H13 broadcasts blocked at once when the wait",
            "timeout expires, instead of asking isblocked and waiting for the notblocked answers,",
            "and nothing else changed: a variant that declares a deadlock too early, which the",
            "timed verifier (early-blocked) must reject. Generated from hcp.ost by",
            "tests/verify/test_verify_fixtures.py.",
        ),
        (
            (
                "H13: (WAITING, C-wait-timeout, S-isblocked, BLOCKED) if waiting-at-job",
                "H13: (WAITING, C-wait-timeout, S-blocked, BLOCKED) if waiting-at-job",
            ),
        ),
        frozenset({"H13"}),
    ),
)


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: v.name)
def test_each_known_bad_fixture_is_hcp_with_its_one_edit(variant):
    hcp = (shipped_dir() / "hcp.ost").read_text()
    path = FIXTURES / f"{variant.name}.ost"
    expected = variant.text(hcp)
    if os.environ.get("UPDATE_FIXTURES") == "1":
        tmp = path.with_suffix(".ost.tmp")
        tmp.write_text(expected)
        tmp.replace(path)
    assert path.read_text() == expected, (
        f"{path.name} is not hcp.ost with its stated edit; regenerate it (module docstring)"
    )
    # the edit is a real one and the only one: the rule tables differ in the stated rules
    mine, theirs = _rules(load(path), variant.name), _rules(load("hcp"), "hcp")
    differ = {
        label for label in mine.keys() | theirs.keys() if mine.get(label) != theirs.get(label)
    }
    assert differ == variant.labels


def _rules(script, name):
    """Each rule label's expansion (one rule per state it applies in), with its guard."""
    table: dict[str, set[tuple[str, str | None]]] = {}
    for r in script.protocol_sets[name].rules:
        table.setdefault(r.label, set()).add((str(r), r.guard and str(r.guard)))
    return table


def test_a_stale_edit_is_reported_not_skipped():
    stale = Variant("x", "x", ("x",), (("H99: no such rule", ""),), frozenset())
    with pytest.raises(ValueError, match="occurs 0 times"):
        stale.text((shipped_dir() / "hcp.ost").read_text())
