"""The paper's 19 rules parse and build into typed rules; the shipped scripts hold exactly the
rules protocol.md lists for them."""

from __future__ import annotations

import pytest

from protocols.builder import build
from protocols.catalog import default_catalog
from protocols.loader import load, read_syntax
from protocols.model import (
    Action,
    ActionKind,
    Address,
    Event,
    EventKind,
    Rule,
    State,
)
from protocols.parser import parse
from protocols.protocol_set import ProtocolSet

# Lin & Hsu (1996), section 4.3, as listed in shared/notes/protocol.md (labels added with a
# colon; H4 without the stray ")" the paper prints after M-offer-help).
PAPER_RULES = """\
H1:  (SEARCHING,   D-large-object,    S-help,           WAITING)
H2:  (SEARCHING,   R-help,            M-offer-help,     S-REPLY)
H3:  (RETURNING,   R-help,            M-offer-help,     R-REPLY)
H4:  (I-RETURNING, R-help,            M-offer-help,     I-REPLY)
H5:  (SUB-FIN,     R-help,            M-offer-help,     I-REPLY)
H6:  (IDLE,        R-help,            M-offer-help,     I-REPLY)
H7:  (~AVAIL,      R-help,            enqueue help,     -)
H8:  (R-AVAIL,     R-accept,          -,                HELPING)
H9:  (S-REPLY,     R-reject,          -,                SEARCHING)
H10: (R-REPLY,     R-reject,          -,                RETURNING)
H11: (I-REPLY,     R-reject,          -,                IDLE)
H12: (WAITING,     R-reply,           M-select-partner, -)
H13: (WAITING,     C-wait-timeout,    S-isblocked,      BLOCKED)
H14: (~WAITING,    R-isblocked,       S-notblocked,     -)
H15: (BLOCKED,     R-notblocked,      -,                WAITING)
H16: (BLOCKED,     C-blocked-timeout, S-blocked,        -)
H17: (BLOCKED,     R-blocked,         M-resolution,     -)
H18: (BLOCKED,     R-accept,          -,                HELPING)
H19: (BLOCKED,     R-reject,          -,                WAITING)
"""

# The paper's rules in a self-contained script: one module set holds the 19 rules and nothing
# else; a second one holds the motion rows of ost-base, which make every state reachable.
PAPER_SCRIPT = f"""\
script paper "H1-H19 as printed"
states SEARCHING, WAITING, HELPING, RETURNING, I-RETURNING, SUB-FIN, IDLE,
       S-REPLY, R-REPLY, I-REPLY, CARRYING, BLOCKED
initial SEARCHING
set AVAIL = {{SEARCHING, RETURNING, I-RETURNING, SUB-FIN, IDLE}}
set R-AVAIL = {{S-REPLY, R-REPLY, I-REPLY}}
send S-help to others
send S-isblocked to others
send S-notblocked to sender
send S-blocked to all
decision M-resolution may enter WAITING sends reply
decision M-offer-help sends reply
decision M-select-partner sends accept, reject
on R-accept sends reject

moduleset paper-rules for cooperation
    raises D-large-object, R-help, R-reply, R-accept, R-reject, R-isblocked, R-notblocked,
           R-blocked, C-wait-timeout, C-blocked-timeout {{
{PAPER_RULES}}}

moduleset paper-motion for motion
    raises D-small-object, C-subarea-searched, C-at-home, C-at-resume-point,
           C-partners-arrived, C-group-complete, C-delivered {{
  X1: (SEARCHING, D-small-object, pick up, CARRYING)
  X2: (SEARCHING, C-subarea-searched, -, SUB-FIN)
  X3: (SUB-FIN, C-at-home, -, IDLE)
  X4: (WAITING, C-partners-arrived, grasp, CARRYING)
  X5: (HELPING, C-group-complete, grasp, CARRYING)
  X6: (CARRYING, C-delivered, release, RETURNING) if subarea-unfinished
  X7: (CARRYING, C-delivered, release, I-RETURNING)
  X8: (RETURNING, C-at-resume-point, -, SEARCHING)
  X9: (I-RETURNING, C-at-home, -, IDLE)
}}

protocol paper = paper-rules, paper-motion
"""

ALL_STATES = (
    "SEARCHING",
    "WAITING",
    "HELPING",
    "RETURNING",
    "I-RETURNING",
    "SUB-FIN",
    "IDLE",
    "S-REPLY",
    "R-REPLY",
    "I-REPLY",
    "CARRYING",
    "BLOCKED",
)
AVAIL = {"SEARCHING", "RETURNING", "I-RETURNING", "SUB-FIN", "IDLE"}
R_AVAIL = {"S-REPLY", "R-REPLY", "I-REPLY"}


@pytest.fixture(scope="module")
def paper(tmp_path_factory: pytest.TempPathFactory) -> ProtocolSet:
    path = tmp_path_factory.mktemp("paper") / "paper.ost"
    path.write_text(PAPER_SCRIPT, encoding="utf-8")
    return build(read_syntax(path), default_catalog().implementations()).default


def _line_of(prefix: str) -> int:
    lines = PAPER_SCRIPT.splitlines()
    return next(i for i, line in enumerate(lines, start=1) if line.startswith(prefix))


def _by_label(ps: ProtocolSet, label: str) -> list[Rule]:
    return [r for r in ps.rules if r.label == label]


def test_paper_rules_parse_in_order_with_their_text():
    syntax = parse(f"moduleset m for cooperation raises R-help {{\n{PAPER_RULES}}}\n", "p.ost")
    (ms,) = syntax.modulesets
    assert [r.label for r in ms.rules] == [f"H{i}" for i in range(1, 20)]
    h4 = ms.rules[3]
    assert (str(h4.state), h4.event, h4.action, h4.target) == (
        "I-RETURNING",
        "R-help",
        "M-offer-help",
        "I-REPLY",
    )
    h7 = ms.rules[6]
    assert h7.state.complement and not h7.state.braces and h7.state.names == ("AVAIL",)
    assert h7.action == "enqueue help" and h7.target is None
    # locations are 1-based and point at the written rule: H1 is on line 2 (after the header)
    assert (ms.rules[0].location.line, ms.rules[0].location.column) == (2, 1)
    assert ms.rules[0].event_location.column == PAPER_RULES.index("D-large-object") + 1


def test_paper_typo_with_the_stray_paren_is_a_syntax_error():
    from protocols.errors import ScriptError

    with pytest.raises(ScriptError) as info:
        parse(
            "moduleset m for c raises R-help {\n"
            "  (I-RETURNING, R-help, M-offer-help), I-REPLY)\n}\n",
            "typo.ost",
        )
    ((loc, message),) = info.value.problems
    assert (loc.file, loc.line, loc.column) == ("typo.ost", 2, 37)
    assert "unexpected ')'" in message and "expected ','" in message


def test_paper_rules_build_with_typed_fields(paper: ProtocolSet):
    (h1,) = _by_label(paper, "H1")
    assert h1.state == State("SEARCHING")
    assert h1.event == Event(EventKind.SENSED, "large-object")
    assert h1.action == Action(ActionKind.SEND, "help")
    assert h1.next_state == State("WAITING")
    assert h1.module == "cooperation"
    assert h1.written_state == "SEARCHING" and h1.guard is None
    assert (h1.location.line, h1.location.column) == (_line_of("H1:"), 1)
    assert paper.sends["help"] is Address.OTHERS
    assert paper.sends["notblocked"] is Address.SENDER
    assert paper.sends["blocked"] is Address.ALL

    (h2,) = _by_label(paper, "H2")
    assert h2.event == Event(EventKind.RECEIVED, "help")
    assert h2.action == Action(ActionKind.DECIDE, "offer-help")
    assert h2.next_state == State("S-REPLY")

    (h12,) = _by_label(paper, "H12")
    assert h12.action == Action(ActionKind.DECIDE, "select-partner")
    assert h12.next_state is None

    (h13,) = _by_label(paper, "H13")
    assert h13.event == Event(EventKind.CONDITION, "wait-timeout")
    assert h13.action == Action(ActionKind.SEND, "isblocked")

    (h8_first, *_) = _by_label(paper, "H8")
    assert h8_first.action.kind is ActionKind.NONE and h8_first.action.label == "-"


def test_state_sets_expand_to_concrete_states(paper: ProtocolSet):
    assert {s.name for s in paper.states} == set(ALL_STATES)
    h7 = _by_label(paper, "H7")
    assert {r.state.name for r in h7} == set(ALL_STATES) - AVAIL
    assert len(h7) == 7
    assert all(r.written_state == "~AVAIL" for r in h7)
    assert all(r.action == Action(ActionKind.COMMAND, "enqueue help") for r in h7)
    assert all(r.next_state is None for r in h7)
    h8 = _by_label(paper, "H8")
    assert {r.state.name for r in h8} == R_AVAIL
    assert all(r.written_state == "R-AVAIL" for r in h8)
    h14 = _by_label(paper, "H14")
    assert {r.state.name for r in h14} == set(ALL_STATES) - {"WAITING"}
    assert paper.state_sets["AVAIL"] == frozenset(State(n) for n in AVAIL)
    # expansion keeps the declared state order
    assert [r.state.name for r in h8] == ["S-REPLY", "R-REPLY", "I-REPLY"]


def test_table_indexes_expanded_rules(paper: ProtocolSet):
    help_event = Event(EventKind.RECEIVED, "help")
    (rule,) = paper.table[State("CARRYING")][help_event]
    assert rule.label == "H7"
    (rule,) = paper.table[State("IDLE")][help_event]
    assert rule.label == "H6"
    assert Event(EventKind.RECEIVED, "accept") not in paper.table[State("SEARCHING")]


def _rows(ps: ProtocolSet) -> set[tuple[str, str, str, str, str]]:
    return {
        (
            r.label,
            r.written_state,
            r.event.label,
            r.action.label,
            r.next_state.name if r.next_state else "-",
        )
        for r in ps.rules
    }


PAPER_ROWS = {
    ("H1", "SEARCHING", "D-large-object", "S-help", "WAITING"),
    ("H2", "SEARCHING", "R-help", "M-offer-help", "S-REPLY"),
    ("H3", "RETURNING", "R-help", "M-offer-help", "R-REPLY"),
    ("H4", "I-RETURNING", "R-help", "M-offer-help", "I-REPLY"),
    ("H5", "SUB-FIN", "R-help", "M-offer-help", "I-REPLY"),
    ("H6", "IDLE", "R-help", "M-offer-help", "I-REPLY"),
    ("H7", "~AVAIL", "R-help", "enqueue help", "-"),
    ("H8", "R-AVAIL", "R-accept", "-", "HELPING"),
    ("H9", "S-REPLY", "R-reject", "-", "SEARCHING"),
    ("H10", "R-REPLY", "R-reject", "-", "RETURNING"),
    ("H11", "I-REPLY", "R-reject", "-", "IDLE"),
    ("H12", "WAITING", "R-reply", "M-select-partner", "-"),
    ("H13", "WAITING", "C-wait-timeout", "S-isblocked", "BLOCKED"),
    ("H14", "~WAITING", "R-isblocked", "S-notblocked", "-"),
    ("H15", "BLOCKED", "R-notblocked", "-", "WAITING"),
    ("H16", "BLOCKED", "C-blocked-timeout", "S-blocked", "-"),
    ("H17", "BLOCKED", "R-blocked", "M-resolution", "-"),
    ("H18", "BLOCKED", "R-accept", "-", "HELPING"),
    ("H19", "BLOCKED", "R-reject", "-", "WAITING"),
}

EXTRA_ROWS = {
    ("X1", "SEARCHING", "D-small-object", "pick up", "CARRYING"),
    ("X2", "SEARCHING", "C-subarea-searched", "-", "SUB-FIN"),
    ("X3", "SUB-FIN", "C-at-home", "-", "IDLE"),
    ("X4", "WAITING", "C-partners-arrived", "grasp", "CARRYING"),
    ("X5", "HELPING", "C-group-complete", "grasp", "CARRYING"),
    ("X6", "CARRYING", "C-delivered", "release", "RETURNING"),
    ("X7", "CARRYING", "C-delivered", "release", "I-RETURNING"),
    ("X8", "RETURNING", "C-at-resume-point", "-", "SEARCHING"),
    ("X9", "I-RETURNING", "C-at-home", "-", "IDLE"),
    ("X10", "~{WAITING, BLOCKED}", "R-reply", "S-reject", "-"),
    ("X13", "HELPING", "C-approach-failed", "withdraw", "RETURNING"),
    ("X14", "HELPING", "C-approach-failed", "withdraw", "I-RETURNING"),
    ("X15", "WAITING", "R-withdraw", "S-help", "-"),
    ("X16", "BLOCKED", "R-withdraw", "S-help", "WAITING"),
}


def test_paper_script_holds_exactly_the_printed_rules(paper: ProtocolSet):
    assert {row for row in _rows(paper) if row[0].startswith("H")} == PAPER_ROWS


def test_hcp_literal_is_the_paper_plus_the_documented_rows():
    ps = load("hcp-literal").default
    assert ps.name == "hcp-literal"
    assert _rows(ps) == PAPER_ROWS | EXTRA_ROWS
    assert {r.label: r.guard for r in ps.rules if r.guard} == {
        "X6": "subarea-unfinished",
        "X13": "subarea-unfinished",
    }
    assert len(_by_label(ps, "H14")) == len(ALL_STATES) - 1


def test_hcp_differs_from_literal_exactly_in_h12_to_h17_and_x11_x12_x16_to_x23():
    literal, fixed = _rows(load("hcp-literal").default), _rows(load("hcp").default)
    h12_literal = ("H12", "WAITING", "R-reply", "M-select-partner", "-")
    h12_fixed = ("H12", "WAITING", "R-reply", "M-select-partner", "WAITING")  # re-enters
    h14_literal = ("H14", "~WAITING", "R-isblocked", "S-notblocked", "-")
    h14_fixed = ("H14", "~{WAITING, BLOCKED, HELPING}", "R-isblocked", "S-notblocked", "-")
    x11 = ("X11", "HELPING", "R-reject", "-", "RETURNING")
    x12 = ("X12", "HELPING", "R-reject", "-", "I-RETURNING")
    x17 = ("X17", "BLOCKED", "C-partners-arrived", "grasp", "CARRYING")
    x18 = ("X18", "HELPING", "R-isblocked", "S-notblocked", "-")
    x19 = ("X19", "WAITING", "R-isblocked", "S-notblocked", "-")
    x20 = ("X20", "BLOCKED", "R-isblocked", "S-notblocked", "-")
    x21 = ("X21", "BLOCKED", "R-withdraw", "S-help", "-")
    x22 = ("X22", "CARRYING", "R-reject", "release", "RETURNING")
    x23 = ("X23", "CARRYING", "R-reject", "release", "I-RETURNING")
    assert literal - fixed == {h12_literal, h14_literal}
    assert fixed - literal == {
        *(h12_fixed, h14_fixed, x11, x12, x17, x18, x19, x20, x21, x22, x23),
    }
    hcp = load("hcp").default
    answering = {r.state for r in _by_label(hcp, "H14")}
    assert State("BLOCKED") not in answering and State("HELPING") not in answering
    assert len(answering) == len(ALL_STATES) - 3
    assert [r.guard for r in hcp.table[State("HELPING")][Event.parse("R-reject")]] == [
        "subarea-unfinished",
        None,
    ]
    # and so does a carrying helper (X22, X23), letting go of the object
    assert [r.guard for r in hcp.table[State("CARRYING")][Event.parse("R-reject")]] == [
        "subarea-unfinished",
        None,
    ]
    # a HELPING robot answers isblocked only while it does not wait at an incomplete group
    assert [r.guard for r in hcp.table[State("HELPING")][Event.parse("R-isblocked")]] == [
        "not-waiting-at-job"
    ]
    # and so does a WAITING one (X19), which times out only there (H13; the literal H13 has
    # no guard)
    assert [r.guard for r in hcp.table[State("WAITING")][Event.parse("R-isblocked")]] == [
        "not-waiting-at-job"
    ]
    timeout = Event.parse("C-wait-timeout")
    assert [r.guard for r in hcp.table[State("WAITING")][timeout]] == ["waiting-at-job"]
    literal_table = load("hcp-literal").default.table
    assert [r.guard for r in literal_table[State("WAITING")][timeout]] == [None]
    # a BLOCKED robot with an offer out is held until it is answered: it neither leaves
    # BLOCKED but by the answer nor resolves again nor broadcasts blocked; it answers
    # isblocked (X20) and asks for help again on a withdraw (X21); in the literal script
    # H15-H17 have no guard (and X17 is not there)
    blocked = State("BLOCKED")
    for event in ("R-notblocked", "R-blocked", "C-blocked-timeout", "C-partners-arrived"):
        assert [r.guard for r in hcp.table[blocked][Event.parse(event)]] == ["no-offer-out"]
    for event in ("R-notblocked", "R-blocked", "C-blocked-timeout"):
        assert [r.guard for r in literal_table[blocked][Event.parse(event)]] == [None]
    assert [r.guard for r in hcp.table[blocked][Event.parse("R-isblocked")]] == ["offer-out"]
    withdraw = hcp.table[blocked][Event.parse("R-withdraw")]
    assert [(r.label, r.guard, r.next_state) for r in withdraw] == [
        ("X16", "no-offer-out", State("WAITING")),
        ("X21", "offer-out", None),
    ]


def test_hcp_no_deadlock_handling_has_no_h13_to_h19_and_no_blocked():
    ps = load("hcp-no-deadlock-handling").default
    labels = {r.label for r in ps.rules}
    assert labels == {f"H{i}" for i in range(1, 13)} | {
        f"X{i}" for i in (*range(1, 11), 13, 14, 15)
    }
    assert State("BLOCKED") not in ps.states
    assert {s.name for s in ps.states} == set(ALL_STATES) - {"BLOCKED"}
    assert not ps.keep
    assert "isblocked" not in ps.sends and "blocked" not in ps.sends
    (x10_row,) = [row for row in _rows(ps) if row[0] == "X10"]
    assert x10_row == ("X10", "~WAITING", "R-reply", "S-reject", "-")


def test_shipped_scripts_declare_modules_initial_and_fates():
    for name in ("hcp", "hcp-literal"):
        ps = load(name).default
        assert ps.modules == ("search", "motion", "cooperation")
        assert ps.initial == State("SEARCHING")
        assert ps.keep == {Event.parse("R-reply"): frozenset({State("BLOCKED")})}
        assert ps.decision_targets["resolution"] == frozenset({State("WAITING")})
        assert ps.terminal == frozenset()


def test_event_and_action_parse():
    assert Event.parse("C-wait-timeout") == Event(EventKind.CONDITION, "wait-timeout")
    for bad in ("X-foo", "R-", "help", ""):
        with pytest.raises(ValueError, match="must start with D-, R- or C-"):
            Event.parse(bad)
    assert Action.parse("  enqueue   help ") == Action(ActionKind.COMMAND, "enqueue help")
    assert Action.parse("-") == Action(ActionKind.NONE, "")
    assert Action.parse("S-reply").label == "S-reply"
    assert Action.parse("M-resolution").kind is ActionKind.DECIDE
    assert Action.parse("pick up").label == "pick up"
