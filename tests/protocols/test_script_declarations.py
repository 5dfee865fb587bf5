"""Issue 12 item 1: the script holds what states do in the world and what decisions, commands
and effects send; the env runs a user script with a state of its own."""

from __future__ import annotations

from pathlib import Path

import pytest

from ost_env.env import OSTParallelEnv
from protocols import ScriptError, load
from protocols.loader import shipped_dir

HCP = (shipped_dir() / "hcp.ost").read_text(encoding="utf-8")

# hcp plus a state of its own: an idle robot at home rests for a wait timeout, then is IDLE
# again (where the help requests it kept meanwhile are answered)
RESTING = HCP.replace('include "ost-base"', 'include "ost-base"\nstates RESTING\n').replace(
    "  X16:",
    "  X30: (IDLE, C-at-home, -, RESTING)\n  X31: (RESTING, C-wait-timeout, -, IDLE)\n  X16:",
)


def _write(tmp_path: Path, text: str, name: str = "user.ost") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _problems(path: Path) -> list[tuple[str, str]]:
    with pytest.raises(ScriptError) as info:
        load(path)
    return [(str(loc), msg) for loc, msg in info.value.problems]


def test_a_state_without_behaviour_is_refused_by_the_env_at_its_declaration(tmp_path):
    path = _write(tmp_path, RESTING)
    with pytest.raises(ScriptError) as info:
        OSTParallelEnv(script=str(path), n_robots=2, n_objects=2, n_max=2)
    ((where, message),) = info.value.problems
    line = RESTING.splitlines().index("states RESTING") + 1
    assert str(where) == f"{path}:{line}:8"
    assert message.startswith("state RESTING declares no behaviour; add 'behaviour NAME for")


def test_a_user_script_with_a_new_state_runs_in_the_env(tmp_path):
    text = RESTING.replace("states RESTING\n", "states RESTING\nbehaviour to-home for RESTING\n")
    env = OSTParallelEnv(script=str(_write(tmp_path, text)), n_robots=3, n_objects=3, n_max=2)
    env.reset(seed=2)
    entered = set()
    while env.agents:
        env.step({a: 0 for a in env.agents})
        entered |= {a.state.name for a in env.robots}
    assert env.delivered == 3
    assert "RESTING" in entered  # the robots at home went on to the new state


def test_a_user_script_with_a_new_state_and_its_own_strategy_runs_in_the_env(tmp_path):
    """The same script, with a strategy of the user's own for every cooperation decision
    (offer help to the farthest requester, accept the farthest repliers), bound through the
    protocol manager: nothing in ost_env changes."""
    from protocols.decisions import FunctionDecider

    asked: list[str] = []

    def farthest(point):
        asked.append(point.kind)
        if point.kind == "offer-help":
            return len(point.options) - 1 if point.options else None
        if point.kind == "select-partner":
            n = min(point.needed, len(point.options))
            return tuple(range(len(point.options) - n, len(point.options)))
        return point.scripted

    text = RESTING.replace("states RESTING\n", "states RESTING\nbehaviour to-home for RESTING\n")
    env = OSTParallelEnv(script=str(_write(tmp_path, text)), n_robots=3, n_objects=3, n_max=2)
    env.reset(seed=4)
    for robot in range(3):
        env.manager.bind(robot, "cooperation", FunctionDecider(farthest))
    entered = set()
    while env.agents:
        env.step({a: 0 for a in env.agents})
        entered |= {a.state.name for a in env.robots}
    assert env.delivered == 3 and "RESTING" in entered
    assert {"offer-help", "select-partner"} <= set(asked)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "behaviour to-job for BLOCKED",
            "behaviour wander for BLOCKED",
            "unknown behaviour wander; the documented behaviours: sweep, to-job, carry, "
            "to-resume, to-home, stand",
        ),
        (
            "behaviour to-job for BLOCKED",
            "behaviour to-job for BLOCKED, WAITING",
            "state WAITING has two behaviours: to-job at",
        ),
        (
            "decision M-offer-help sends reply",
            "decision M-offer-help sends reply, accept",
            "decision M-offer-help sends reply, accept, but its implementation sends reply; "
            "write exactly what it sends",
        ),
        (
            "on R-accept sends reject",
            "on R-accept sends reject, help",
            "effect R-accept sends reject, help, but its implementation sends reject",
        ),
    ],
    ids=["unknown", "twice", "decision-mismatch", "effect-mismatch"],
)
def test_declarations_are_checked_at_their_line(tmp_path, old, new, message):
    text = HCP.replace(old, new)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if t.startswith(new))
    path = _write(tmp_path, text)
    ((where, got),) = _problems(path)
    assert where.startswith(f"{path}:{line}:")
    assert got.startswith(message)


@pytest.mark.parametrize(
    ("line", "rule", "wanted"),
    [
        ("decision M-select-partner sends accept, reject\n", "H12", "decision M-select-partner"),
        ("on R-accept sends reject", "H8", "on R-accept sends reject"),
    ],
)
def test_an_undeclared_send_is_reported_at_the_rule(tmp_path, line, rule, wanted):
    text = HCP.replace(line, "")
    path = _write(tmp_path, text)
    found = _problems(path)
    at = next(i for i, t in enumerate(text.splitlines(), 1) if t.strip().startswith(rule + ":"))
    assert any(
        w == f"{path}:{at}:3" and m.startswith(f"{rule}:") and f"no '{wanted}" in m
        for w, m in found
    ), found


def test_show_lists_what_decisions_send_and_each_state_behaviour():
    ps = load("hcp").default
    assert ps.emits[("decision", "M-select-partner")] == {"accept", "reject"}
    assert ps.emits[("command", "withdraw")] == {"withdraw"}
    assert {s.name: b for s, b in ps.behaviours.items()}["BLOCKED"] == "to-job"
    assert ps.message_kinds == {
        "help", "reply", "accept", "reject", "isblocked", "notblocked", "blocked", "withdraw"
    }  # fmt: skip
