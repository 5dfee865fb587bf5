"""Build-time checks added for issues 8 and 9: duplicate rule labels, the states a decision may
enter, and the script-language papercuts (errors at the user's own file, a missing ``}``
reported where its module set opened, an unknown state reported once)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from ost_env import ost_v0
from ost_env.config import OSTConfig
from ost_env.world.generator import ObjectSpec, robot_starts
from ost_env.world.layout import partition
from protocols.errors import ScriptError
from protocols.loader import load, shipped_dir
from protocols.model import ActionKind
from protocols.parser import DECLARATION_KEYWORDS
from protocols.strategies import DECISIONS

HCP = (shipped_dir() / "hcp.ost").read_text(encoding="utf-8")
BASE = "states A, B\ninitial A\nsend S-ping to others\n"


def twin_deadlock() -> list[ObjectSpec]:
    """N = 2, an object needing both robots beside each start (tests/ost_env/scenes.py): both
    robots wait, time out, block, and M-resolution sends the higher-priority one to WAITING."""
    params = OSTConfig(n_robots=2, n_max=2).physics
    starts = robot_starts(params, partition(2, params.area_width, params.area_height))
    return [
        ObjectSpec((float(x) + 1.0, float(y) + 0.6), (float(x) + 1.0, 15.0), 2) for x, y in starts
    ]


def _problems(folder: Path, text: str, name: str = "bad.ost") -> list[tuple[str, str]]:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ScriptError) as info:
        load(path)
    return [(str(loc), message) for loc, message in info.value.problems]


def _line_of(text: str, needle: str) -> int:
    """The 1-based line of ``text`` that holds ``needle`` (once)."""
    (found,) = [i for i, line in enumerate(text.splitlines(), start=1) if needle in line]
    return found


# -- duplicate rule labels -----------------------------------------------------------------
def test_a_duplicate_label_in_hcp_is_an_error_at_the_second(tmp_path: Path) -> None:
    # issue 8: accepted. H12 relabelled H11: the second H11 (line of H12) names the first.
    text = HCP.replace("H12:", "H11:")
    first, second = _line_of(HCP, "H11:"), _line_of(HCP, "H12:")
    path = tmp_path / "bad.ost"
    assert _problems(tmp_path, text) == [
        (
            f"{path}:{second}:3",
            f"rule label H11 is used twice: first by the rule at {path}:{first}:3; "
            f"labels must be unique within a protocol set",
        )
    ]


def test_a_label_of_an_included_module_set_reused_in_the_protocol(tmp_path: Path) -> None:
    # X1 labels a rule of ost-search (included); the user's own X1 is the second
    text = HCP.replace("X10:", "X1:")
    line = _line_of(HCP, "X10:")
    base = shipped_dir() / "ost-base.ost"
    base_line = _line_of(base.read_text(encoding="utf-8"), "X1:")
    ((where, message),) = _problems(tmp_path, text)
    assert where == f"{tmp_path / 'bad.ost'}:{line}:3"
    assert message.startswith("rule label X1 is used twice: first by the rule at ")
    assert message.endswith(
        f"ost-base.ost:{base_line}:3 of module set ost-search; labels "
        "must be unique within a protocol set"
    )


def test_one_label_in_module_sets_of_different_protocol_sets_is_fine(tmp_path: Path) -> None:
    text = BASE + (
        "moduleset m for core raises D-go, R-ping {\n  r1: (A, D-go, S-ping, B)\n"
        "  r2: (B, R-ping, -, A)\n}\n"
        "moduleset n for core raises D-go, R-ping {\n  r1: (A, D-go, -, B)\n"
        "  r2: (B, R-ping, -, A)\n}\n"
        "protocol p = m\nprotocol q = n\nrobots all use p\n"
    )
    path = tmp_path / "ok.ost"
    path.write_text(text, encoding="utf-8")
    assert sorted(load(path).protocol_sets) == ["p", "q"]


# -- the states a decision may enter -------------------------------------------------------
def test_every_shipped_decision_states_what_it_may_enter() -> None:
    assert {name: cls.may_enter for name, cls in DECISIONS.items()} == {  # type: ignore[attr-defined]
        "offer-help": frozenset(),
        "select-partner": frozenset(),
        "resolution": frozenset({"WAITING"}),
    }


def test_may_enter_covers_what_decisions_do_in_the_twin_deadlock() -> None:
    """The oracle is the episode: every decision's firing that changed the robot's state to
    something else than its rule's next state entered a state of its ``may_enter``."""
    env = ost_v0.parallel_env(
        n_robots=2, objects=twin_deadlock(), max_cycles=4000, record_trace=True
    )
    env.reset(seed=0)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    rules = {r.label: r for r in env.script.default.rules}
    entered: set[tuple[str, str]] = set()
    for f in env.manager.engine.firings:
        rule = rules[f.rule]
        planned = rule.next_state.name if rule.next_state else f.state
        if rule.action.kind is ActionKind.DECIDE and f.next_state not in (planned, f.state):
            entered.add((rule.action.name, f.next_state))
    # the scene really exercises the decision's own state (H17: the highest goes to WAITING)
    assert entered == {("resolution", "WAITING")}
    assert all(state in DECISIONS[d].may_enter for d, state in entered)  # type: ignore[attr-defined]


def test_deleting_the_decision_line_of_hcp_fails_check_at_the_rule(tmp_path: Path) -> None:
    # issue 8: check passed, and the N = 2 twin scene died with RuntimeError at tick 863
    text = HCP.replace("decision M-resolution may enter WAITING\n", "")
    line = _line_of(text, "H17:")
    assert _problems(tmp_path, text) == [
        (
            f"{tmp_path / 'bad.ost'}:{line}:3",
            "H17: M-resolution may enter WAITING instead of the rule's next state, but the "
            "script has no 'decision M-resolution may enter WAITING' line",
        )
    ]


def test_retargeting_the_decision_line_of_hcp_fails_check_at_the_line(tmp_path: Path) -> None:
    text = HCP.replace("may enter WAITING", "may enter BLOCKED")
    line = _line_of(text, "may enter BLOCKED")
    assert _problems(tmp_path, text) == [
        (
            f"{tmp_path / 'bad.ost'}:{line}:10",
            "decision M-resolution may enter BLOCKED, but its implementation may enter "
            "WAITING; write 'decision M-resolution may enter WAITING'",
        )
    ]


@pytest.mark.parametrize("edit", ["delete", "retarget"])
def test_the_env_refuses_the_broken_decision_line_before_the_episode(
    tmp_path: Path, edit: str
) -> None:
    old = "decision M-resolution may enter WAITING\n"
    new = "" if edit == "delete" else "decision M-resolution may enter BLOCKED\n"
    path = tmp_path / "bad.ost"
    path.write_text(HCP.replace(old, new), encoding="utf-8")
    with pytest.raises(ValueError, match=rf"cannot be used:\n{path}:\d+:\d+: .*M-resolution"):
        ost_v0.parallel_env(n_robots=2, objects=twin_deadlock(), script=str(path))


ANCHOR = "decision M-resolution may enter WAITING"


@pytest.mark.parametrize(
    ("lines", "at", "message"),
    [
        (
            [ANCHOR, "decision M-offer-help may enter IDLE"],
            1,
            "decision M-offer-help may enter IDLE, but its implementation may enter no state "
            "of its own; remove this line",
        ),
        (
            ["decision M-resolution may enter WAITING, IDLE"],
            0,
            "decision M-resolution may enter WAITING, IDLE, but its implementation may enter "
            "WAITING; write 'decision M-resolution may enter WAITING'",
        ),
        (
            [ANCHOR, "decision M-guess may enter IDLE"],
            1,
            "decision M-guess has no implementation; known: M-offer-help, M-resolution, "
            "M-select-partner",
        ),
        (
            [ANCHOR, ANCHOR],
            1,
            "M-resolution has two 'may enter' declarations; first at {path}:{line}:10",
        ),
    ],
    ids=["none-needed", "one-too-many", "unknown-decision", "twice"],
)
def test_a_decision_line_must_say_exactly_what_the_decision_may_enter(
    tmp_path: Path, lines: list[str], at: int, message: str
) -> None:
    path = tmp_path / "bad.ost"
    line = _line_of(HCP, ANCHOR) + at
    text = HCP.replace(ANCHOR, "\n".join(lines))
    expected = message.format(path=path, line=_line_of(HCP, ANCHOR))
    assert _problems(tmp_path, text) == [(f"{path}:{line}:10", expected)]


# -- papercuts of issue 9 ------------------------------------------------------------------
NO_WAY_OUT = """\
script noway
include "ost-base"
send S-reject to sender
moduleset c for cooperation raises R-help, R-accept, R-reject {
  H2:  (SEARCHING, R-help, M-offer-help, S-REPLY)
  H8:  (R-AVAIL, R-accept, -, HELPING)
  H9:  (S-REPLY, R-reject, -, SEARCHING)
  H11: (I-REPLY, R-reject, -, IDLE)
  H10: (R-REPLY, R-reject, -, RETURNING)
  H3:  (RETURNING, R-help, M-offer-help, R-REPLY)
  H4:  ({I-RETURNING, SUB-FIN}, R-help, M-offer-help, I-REPLY)
}
protocol p = ost-search, ost-motion, c
decision M-offer-help sends reply
on R-accept sends reject
"""


def test_no_way_out_in_a_user_script_is_reported_in_the_users_file(tmp_path: Path) -> None:
    # IDLE is declared in ost-base, but it is the user's module set that gives it no way out
    base = shipped_dir() / "ost-base.ost"
    idle = base.read_text(encoding="utf-8").splitlines()[8].index("IDLE") + 1
    problems = _problems(tmp_path, NO_WAY_OUT)
    assert problems == [
        (
            f"{tmp_path / 'bad.ost'}:13:10",
            f"p: state IDLE (declared at protocols/scripts/ost-base.ost:9:{idle}) has no way "
            f"out; declare it 'terminal' if that is intended",
        )
    ]


MISSING_BRACE = """\
script brace
include "ost-base"
moduleset c for cooperation raises R-help {
  H2:  (SEARCHING, R-help, -, S-REPLY)

moduleset mine for other raises R-x {
}
protocol p = ost-search, ost-motion, c
"""


def test_a_missing_brace_is_reported_where_the_module_set_opened(tmp_path: Path) -> None:
    # issue 9: "unexpected 'mine'; expected ':'"
    assert _problems(tmp_path, MISSING_BRACE) == [
        (
            f"{tmp_path / 'bad.ost'}:3:43",
            "missing '}': module set c opened here is still open at line 6, where "
            "'moduleset' begins a new declaration",
        )
    ]


def test_a_missing_brace_at_the_end_of_the_file(tmp_path: Path) -> None:
    text = MISSING_BRACE.split("\n\n")[0] + "\n  # the end\n"
    assert _problems(tmp_path, text) == [
        (
            f"{tmp_path / 'bad.ost'}:3:43",
            "missing '}': module set c opened here is still open at the end of the file",
        )
    ]


DECLARATIONS = {
    "include": 'include "ost-base"',
    "script": 'script s "t"',
    "states": "states C",
    "initial": "initial A",
    "terminal": "terminal A",
    "set": "set S = {A}",
    "send": "send S-x to all",
    "decision": "decision M-resolution may enter A",
    "keep": "keep R-x in A",
    "drop": "drop R-x",
    "moduleset": "moduleset n for x raises R-x {",
    "protocol": "protocol q = m",
    "robots": "robots all use q",
    "behaviour": "behaviour sweep for A",
    "command": "command withdraw sends withdraw",
    "on": "on R-accept sends reject",
}


def test_every_declaration_keyword_is_known_to_the_missing_brace_report() -> None:
    grammar = (shipped_dir().parent / "grammar.lark").read_text(encoding="utf-8")
    firsts = {m[1].strip('"') for m in re.finditer(r"^\w+_decl: (\S+)", grammar, re.M)}
    assert firsts - {"KEEP"} | {"keep", "drop"} == set(DECLARATIONS) == DECLARATION_KEYWORDS


@pytest.mark.parametrize("keyword", sorted(DECLARATIONS))
def test_a_missing_brace_before_any_declaration(tmp_path: Path, keyword: str) -> None:
    text = "moduleset m for core raises D-go {\n  (A, D-go, -, A)\n" + DECLARATIONS[keyword]
    ((where, message),) = _problems(tmp_path, text + "\n")
    assert where == f"{tmp_path / 'bad.ost'}:1:34"
    assert message == (
        f"missing '}}': module set m opened here is still open at line 3, where "
        f"'{keyword}' begins a new declaration"
    )


def test_a_syntax_error_inside_a_rule_is_still_reported_where_it_is(tmp_path: Path) -> None:
    text = "moduleset m for core raises D-go {\n  (A, D-go, -, A)\n  (A, D-go -, A)\n}\n"
    assert _problems(tmp_path, text) == [
        (f"{tmp_path / 'bad.ost'}:3:12", "unexpected '-'; expected ','")
    ]


def test_an_unknown_state_in_a_user_script_is_reported_once(tmp_path: Path) -> None:
    # issue 9: twice, and followed by the unreachable states the dropped rule left behind
    text = NO_WAY_OUT.replace("(I-REPLY, R-reject", "(I-REPLI, R-reject")
    ((where, message),) = _problems(tmp_path, text)
    assert where == f"{tmp_path / 'bad.ost'}:8:9"
    assert message.startswith("unknown state or state set I-REPLI; known: SEARCHING, ")


# -- a mistake is reported once, without the findings that follow from it ------------------------
def test_an_unknown_initial_state_is_the_only_finding(tmp_path: Path) -> None:
    # it was followed by "state X is unreachable from the initial state ?" for every state
    text = 'script t\ninclude "ost-base"\ninitial SEARCHNG\nprotocol p = ost-search, ost-motion\n'
    (problem,) = _problems(tmp_path, text)
    assert problem[0] == f"{tmp_path / 'bad.ost'}:3:9"
    assert problem[1].startswith("unknown state SEARCHNG; declared states: SEARCHING, ")


def test_an_unknown_module_set_in_a_protocol_is_the_only_finding(tmp_path: Path) -> None:
    # the protocol set without its cooperation module set left states unreachable or with no
    # way out, each reported before the misspelt name that caused them
    text = HCP.replace(
        "protocol hcp = ost-search, ost-motion, hcp-cooperation",
        "protocol hcp = ost-search, ost-motion, hcp-coop",
    )
    assert text != HCP
    line = _line_of(text, "protocol hcp =")
    (problem,) = _problems(tmp_path, text)
    assert problem[0].startswith(f"{tmp_path / 'bad.ost'}:{line}:")
    assert problem[1].startswith("unknown module set 'hcp-coop'; declared: ")
