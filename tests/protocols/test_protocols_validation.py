"""Every check of the builder fires on a small bad script, at the place the mistake was written."""

from __future__ import annotations

from pathlib import Path

import pytest

from protocols.builder import build
from protocols.catalog import default_catalog
from protocols.errors import ScriptError
from protocols.loader import load
from protocols.parser import parse
from protocols.protocol_set import Script

# A minimal valid script; the bad variants below add or change one line of it.
BASE = """\
states A, B
initial A
send S-ping to others
moduleset m for core raises D-go, R-ping {
  r1: (A, D-go, S-ping, B)
  r2: (B, R-ping, -, A)
}
protocol p = m
"""


def _write(folder: Path, text: str, name: str = "bad.ost") -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def _with_rule(rule: str, extra: str = "") -> str:
    """BASE with ``rule`` as a third rule (line 7) and ``extra`` declarations after it all."""
    return BASE.replace("  r2: (B, R-ping, -, A)\n", f"  r2: (B, R-ping, -, A)\n  {rule}\n") + extra


def _problems(folder: Path, text: str) -> list[tuple[str, str]]:
    """The problems of a script as (``file:line:column``, message), in reported order."""
    path = _write(folder, text)
    with pytest.raises(ScriptError) as info:
        load(path)
    return [(str(loc), message) for loc, message in info.value.problems]


def _only(folder: Path, text: str, line: int, column: int) -> str:
    """Assert the script has exactly one problem, at ``line:column``; return its message."""
    problems = _problems(folder, text)
    path = folder / "bad.ost"
    assert [where for where, _ in problems] == [f"{path}:{line}:{column}"], problems
    return problems[0][1]


def test_base_script_is_valid(tmp_path: Path):
    script = load(_write(tmp_path, BASE))
    assert isinstance(script, Script)
    assert script.name == "bad"  # no script line: named after the file
    assert [r.label for r in script.default.rules] == ["r1", "r2"]


def test_syntax_error_names_what_was_expected(tmp_path: Path):
    text = BASE.replace("(A, D-go, S-ping, B)", "(A, D-go S-ping, B)")
    message = _only(tmp_path, text, 5, 16)
    assert message == "unexpected 'S-ping'; expected ','"


def test_syntax_error_at_end_of_file(tmp_path: Path):
    message = _only(tmp_path, BASE + "robots all use", 9, 12)
    assert message == "unexpected end of file; expected a name"


def test_syntax_error_on_a_bad_address(tmp_path: Path):
    text = BASE.replace("send S-ping to others", "send S-ping to everyone")
    assert _only(tmp_path, text, 3, 16) == ("unexpected 'everyone'; expected all, others or sender")


def test_unknown_state_as_rule_target(tmp_path: Path):
    message = _only(tmp_path, _with_rule("r3: (A, R-ping, -, C)"), 7, 22)
    assert message == "unknown state C; declared states: A, B"


@pytest.mark.parametrize("expr", ["{A, Z}", "~{B, Z}"])
def test_unknown_state_in_a_state_expression(tmp_path: Path, expr: str):
    message = _only(tmp_path, _with_rule(f"r3: ({expr}, R-ping, -, B)"), 7, 8)
    assert message == "unknown state or state set Z; known: A, B"


def test_unknown_state_alone_is_reported_once(tmp_path: Path):
    # issue 9: it was reported twice, also as "state expression Z selects no state"
    problems = _problems(tmp_path, _with_rule("r3: (Z, R-ping, -, B)"))
    where = f"{tmp_path / 'bad.ost'}:7:8"
    assert problems == [(where, "unknown state or state set Z; known: A, B")]


def test_state_expression_of_known_states_that_selects_none(tmp_path: Path):
    message = _only(tmp_path, _with_rule("r3: (~{A, B}, R-ping, -, B)"), 7, 8)
    assert message == "state expression ~{A, B} selects no state"


def test_state_set_is_known_in_messages_and_resolves(tmp_path: Path):
    text = _with_rule("r3: (~S, R-ping, -, B)", "set S = {B}\n")
    (rule,) = [r for r in load(_write(tmp_path, text)).default.rules if r.label == "r3"]
    assert (rule.state.name, rule.written_state) == ("A", "~S")
    bad = _with_rule("r3: ({A, Z}, R-ping, -, B)", "set S = {B}\n")
    assert _only(tmp_path, bad, 7, 8) == "unknown state or state set Z; known: A, B, S"


def test_unknown_event_kind_prefix(tmp_path: Path):
    message = _only(tmp_path, _with_rule("r3: (A, X-ping, -, B)"), 7, 11)
    assert message == "event 'X-ping' must start with D-, R- or C- followed by a name"


def test_event_not_raised_by_any_module_set(tmp_path: Path):
    message = _only(tmp_path, _with_rule("r3: (A, C-tick, -, B)"), 7, 3)
    assert message == (
        "r3: event C-tick is not raised by any module set of protocol set 'p' "
        "(raised: D-go, R-ping)"
    )


def test_duplicate_state_event_pair_without_guards(tmp_path: Path):
    path = tmp_path / "bad.ost"
    message = _only(tmp_path, _with_rule("r3: (A, D-go, -, B)"), 7, 3)
    assert message == (
        f"r3 and r1 ({path}:5:3) both handle (A, D-go); order them by giving every "
        f"rule but the last an 'if GUARD'"
    )


def test_duplicate_found_through_a_state_set(tmp_path: Path):
    message = _only(tmp_path, _with_rule("r3: (~B, D-go, -, B)"), 7, 3)
    assert "r3 and r1" in message and "both handle (A, D-go)" in message


def test_guarded_alternatives_are_accepted_in_written_order(tmp_path: Path):
    text = BASE.replace(
        "r1: (A, D-go, S-ping, B)", "r1: (A, D-go, S-ping, B) if subarea-unfinished"
    ).replace("  r2: (B, R-ping, -, A)\n", "  r2: (B, R-ping, -, A)\n  r3: (A, D-go, -, B)\n")
    ps = load(_write(tmp_path, text)).default
    rules = ps.table[ps.initial][next(e for e in ps.events if e.label == "D-go")]
    assert [(r.label, r.guard) for r in rules] == [("r1", "subarea-unfinished"), ("r3", None)]


def test_guard_on_the_last_alternative_only_is_still_a_duplicate(tmp_path: Path):
    message = _only(tmp_path, _with_rule("r3: (A, D-go, -, B) if subarea-unfinished"), 7, 3)
    assert "r3 and r1" in message and "both handle (A, D-go)" in message


def test_duplicate_across_modules(tmp_path: Path):
    text = BASE + "moduleset n for other raises D-go {\n  r9: (A, D-go, -, B)\n}\n"
    text = text.replace("protocol p = m\n", "") + "protocol p = m, n\n"
    problems = _problems(tmp_path, text)
    messages = [m for _, m in problems]
    assert any("r9 and r1" in m and "in different modules" in m for m in messages), problems
    assert {where.rsplit(":", 2)[-2] for where, _ in problems} == {"9"}


def test_unreachable_state(tmp_path: Path):
    text = BASE.replace("states A, B", "states A, B, C")
    text = text.replace(
        "  r2: (B, R-ping, -, A)\n", "  r2: (B, R-ping, -, A)\n  (C, R-ping, -, A)\n"
    )
    message = _only(tmp_path, text, 1, 14)
    assert message == "p: state C is unreachable from the initial state A"


def test_state_with_no_way_out_and_terminal(tmp_path: Path):
    text = BASE.replace("states A, B", "states A, B, C")
    text = text.replace("  r2: (B, R-ping, -, A)\n", "  r2: (B, R-ping, -, A)\n  (B, D-go, -, C)\n")
    message = _only(tmp_path, text, 1, 14)
    assert message == "p: state C has no way out; declare it 'terminal' if that is intended"
    # a self-loop is no way out either
    looping = text.replace("  (B, D-go, -, C)\n", "  (B, D-go, -, C)\n  (C, D-go, -, C)\n")
    assert "has no way out" in _only(tmp_path, looping, 1, 14)
    ps = load(_write(tmp_path, text + "terminal C\n")).default
    assert [s.name for s in ps.states if s in ps.terminal] == ["C"]


def test_decision_target_makes_a_state_reachable(tmp_path: Path):
    # M-resolution may enter WAITING (its implementation's may_enter): declared, that state is
    # reachable through the decision alone
    text = BASE.replace("states A, B", "states A, B, WAITING")
    text += "decision M-resolution may enter WAITING sends reply\n"
    text = text.replace(
        "  r2: (B, R-ping, -, A)\n",
        "  r2: (B, R-ping, -, A)\n  (B, D-go, M-resolution, -)\n  (WAITING, D-go, -, A)\n",
    )
    targets = load(_write(tmp_path, text)).default.decision_targets["resolution"]
    assert [s.name for s in targets] == ["WAITING"]


def test_decision_with_no_implementation(tmp_path: Path):
    message = _only(tmp_path, _with_rule("r3: (B, D-go, M-guess, A)"), 7, 3)
    assert message == (
        "r3: decision M-guess has no implementation; "
        "known: M-offer-help, M-resolution, M-select-partner"
    )


def test_command_with_no_implementation(tmp_path: Path):
    message = _only(tmp_path, _with_rule("r3: (B, D-go, dance a jig, A)"), 7, 3)
    assert message == (
        "r3: command 'dance a jig' has no implementation; "
        "known: enqueue help, grasp, pick up, release, withdraw"
    )


def test_guard_with_no_implementation(tmp_path: Path):
    text = BASE.replace("r1: (A, D-go, S-ping, B)", "r1: (A, D-go, S-ping, B) if lucky")
    message = _only(tmp_path, text, 5, 3)
    assert message == (
        "r1: guard 'lucky' has no implementation; known: no-offer-out, not-waiting-at-job, "
        "offer-out, subarea-unfinished, waiting-at-job"
    )


def test_send_with_no_send_declaration(tmp_path: Path):
    message = _only(tmp_path, _with_rule("r3: (B, D-go, S-pong, A)"), 7, 3)
    assert message == "r3: S-pong has no 'send S-pong to all|others|sender' line"


def test_send_to_sender_needs_a_message_event(tmp_path: Path):
    extra = "send S-back to sender\n"
    message = _only(tmp_path, _with_rule("r3: (B, D-go, S-back, A)", extra), 7, 3)
    assert message == (
        "r3: S-back is sent to the sender, but D-go is not a message event and has no sender"
    )
    fine = BASE.replace("(B, R-ping, -, A)", "(B, R-ping, S-back, A)") + extra
    assert load(_write(tmp_path, fine)).default.rules[1].action.label == "S-back"


def test_unknown_module_set_in_a_protocol(tmp_path: Path):
    text = BASE.replace("protocol p = m", "protocol p = m, nope")
    message = _only(tmp_path, text, 8, 17)
    assert message == "unknown module set 'nope'; declared: m"


def test_two_module_sets_for_one_module(tmp_path: Path):
    text = BASE.replace("protocol p = m\n", "") + (
        "moduleset m2 for core raises D-go {\n}\nprotocol p = m, m2\n"
    )
    message = _only(tmp_path, text, 10, 17)
    assert message == "protocol set 'p' loads two module sets into core"


def test_unknown_protocol_in_robots(tmp_path: Path):
    message = _only(tmp_path, BASE + "robots 0, 1 use q\n", 9, 17)
    assert message == "unknown protocol set 'q'; declared: p"


def test_robots_assigned_twice(tmp_path: Path):
    text = BASE + "robots 0, 1 use p\nrobots 1 use p\n"
    assert _only(tmp_path, text, 10, 14) == "robots [1] are assigned twice"


def test_include_cycle(tmp_path: Path):
    _write(tmp_path, 'include "second"\n' + BASE, "first.ost")
    second = _write(tmp_path, 'include "first.ost"\nstates C\n', "second.ost")
    with pytest.raises(ScriptError) as info:
        load(tmp_path / "first.ost")
    ((loc, message),) = info.value.problems
    assert (loc.file, loc.line, loc.column) == (str(second), 1, 9)
    assert message == "include 'first.ost' forms a cycle: first.ost -> second.ost -> first.ost"


def test_include_of_itself(tmp_path: Path):
    message = _only(tmp_path, 'include "bad"\n' + BASE, 1, 9)
    assert message == "include 'bad' forms a cycle: bad.ost -> bad.ost"


def test_include_of_a_missing_file(tmp_path: Path):
    message = _only(tmp_path, BASE + 'include "nothere"\n', 9, 9)
    assert message == (
        "include 'nothere': no such file next to bad.ost or among the shipped scripts"
    )


def test_include_puts_included_declarations_first(tmp_path: Path):
    _write(tmp_path, "states A, B\ninitial A\nsend S-ping to others\n", "common.ost")
    own = BASE.replace("states A, B\ninitial A\nsend S-ping to others\n", 'include "common"\n')
    script = load(_write(tmp_path, own))
    assert [s.name for s in script.default.states] == ["A", "B"]


def test_state_set_clashing_with_a_state(tmp_path: Path):
    message = _only(tmp_path, BASE + "set A = {B}\n", 9, 5)
    assert message == "state set A clashes with a state or set of that name"


def test_keep_fate_for_a_non_message_event(tmp_path: Path):
    message = _only(tmp_path, BASE + "keep D-go in B\n", 9, 1)
    assert message == "only message events (R-) have a fate; D-go is not"


def test_keep_fate_for_a_message_no_module_raises(tmp_path: Path):
    message = _only(tmp_path, BASE + "keep R-pong\n", 8, 10)
    assert message == "p: keep names R-pong, which no module raises"


def test_drop_cancels_an_earlier_keep(tmp_path: Path):
    ps = load(_write(tmp_path, BASE + "keep R-ping in A\ndrop R-ping\n")).default
    assert not ps.keep


def test_all_problems_are_reported_together_sorted_by_place(tmp_path: Path):
    text = _with_rule("r3: (A, C-tick, dance, Q)", "set B = {A}\n")
    problems = _problems(tmp_path, text)
    path = tmp_path / "bad.ost"
    assert [where for where, _ in problems] == [f"{path}:7:26", f"{path}:10:5"]
    with pytest.raises(ScriptError) as info:
        load(path)
    assert str(info.value).splitlines() == [f"{where}: {message}" for where, message in problems]


def test_parse_and_build_without_files():
    impl = default_catalog().implementations()
    script = build(parse(BASE, "inline.ost"), impl)
    assert script.name == "inline"
    with pytest.raises(ScriptError) as info:
        build(parse(BASE.replace("initial A\n", ""), "inline.ost"), impl)
    assert ("inline.ost:1:1", "the script declares no initial state") in [
        (str(loc), m) for loc, m in info.value.problems
    ]


def test_unknown_script_name_lists_shipped_scripts():
    with pytest.raises(ScriptError, match=r"unknown script 'nonesuch': not a file.*hcp-literal"):
        load("nonesuch")
