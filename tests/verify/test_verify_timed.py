"""Issue 12: ``verify --timed``: integer clocks, and no ``blocked`` broadcast while some robot
is neither WAITING nor BLOCKED nor standing at a job it joined. Witnesses are checked on the
witness itself; the clocks are checked against their definition on every explored state and
step."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from variants import WITHOUT_X19

from protocols import load
from protocols.loader import shipped_dir
from protocols.verify.counterexample import path_to
from protocols.verify.explore import explore
from protocols.verify.model import R_STATE
from protocols.verify.properties import check
from protocols.verify.run import verify
from protocols.verify.step import R_ARRIVED, R_OFFERED
from protocols.verify.timed import TimedSystem
from protocols.verify.world import Scene

FIXTURES = Path(__file__).resolve().parent / "fixtures"
EARLY = FIXTURES / "hcp-early-blocked.ost"  # H13 broadcasts blocked at the wait timeout
WAIT_FROM_ENTRY = FIXTURES / "hcp-wait-from-entry.ost"  # hcp's H12 as printed, without X17


def _hcp_edited(tmp_path: Path, name: str, edits: dict[str, str]) -> Path:
    """The shipped hcp with each text ``old`` (which must be there) replaced by ``new``."""
    text = (shipped_dir() / "hcp.ost").read_text()
    for old, new in edits.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def _blocked_steps(system, graph):
    """(source key, transition) of every step that broadcasts blocked."""
    return [
        (k, t)
        for k in graph.keys
        for t in system.successors(k)
        if any(m[0] == "blocked" for m in t.sent)
    ]


def test_a_variant_that_declares_at_once_is_caught_with_a_genuine_witness():
    # N = 2: robot 1 carries its n = 1 object (for as long as it likes), robot 0 waits on
    # its n = 2 object, times out, and this variant broadcasts blocked at once
    system = TimedSystem(load(EARLY), 2)
    graph = explore(system, [Scene(2, (0, 1), (2, 1))])
    findings = check(graph, system.behaviour)
    assert [f.prop for f in findings] == ["early-blocked"]
    f = findings[0]
    key = graph.keys[f.state]
    step = list(system.successors(key))[f.step]
    # the witness step itself: it broadcasts blocked, and some robot is not WAITING/BLOCKED
    assert "blocked" in {m[0] for m in step.sent}
    assert {rk[R_STATE] for rk in key[2]} - {"WAITING", "BLOCKED"}
    assert any(x.rule == "H13" for x in step.firings)


def test_the_counterexample_table_ends_with_the_broadcast():
    verdict = verify(load(EARLY), robots=2, objects=2, n_max=2, timed={})
    assert [f.prop for f in verdict.findings] == ["early-blocked"]
    last = verdict.reports[0].strip().splitlines()[-1]
    assert "C-wait-timeout" in last and "S-blocked" in last
    assert "time passes" in verdict.reports[0]


def test_a_wait_counted_from_entering_waiting_declares_while_a_helper_is_on_its_way():
    # hcp before its H12 re-entered WAITING: an accept sent just before the wait timeout
    # expires leaves the owner BLOCKED while its new helper (HELPING, which in this variant
    # does not answer isblocked: no X18) travels. hcp restarts the wait on each reply and is
    # clean on the same scene.
    scene = Scene(2, (0, 1), (1, 2))
    system = TimedSystem(load(WAIT_FROM_ENTRY), 2)
    graph = explore(system, [scene])
    findings = check(graph, system.behaviour)
    assert [f.prop for f in findings] == ["early-blocked"]
    assert "(on its way)" in findings[0].message or "CARRYING" in findings[0].message
    travelling = [
        (k, t)
        for k, t in _blocked_steps(system, graph)
        if t.flag and "HELPING (on its way)" in t.flag
    ]
    assert travelling
    key = travelling[0][0]
    assert sorted(rk[R_STATE] for rk in key[2]) == ["BLOCKED", "HELPING"]
    hcp = TimedSystem(load("hcp"), 2)
    assert check(explore(hcp, [scene]), hcp.behaviour) == []


def test_a_blocked_owner_not_told_its_partners_arrived_declares_while_its_helper_carries():
    # without X17 the helper carries (X5) while its owner stays BLOCKED and broadcasts
    scene = Scene(2, (0, 1), (1, 2))
    system = TimedSystem(load(WAIT_FROM_ENTRY), 2)
    graph = explore(system, [scene])
    carrying = [(k, t) for k, t in _blocked_steps(system, graph) if t.flag and "CARRYING" in t.flag]
    assert carrying
    key, t = carrying[0]
    assert key[2][t.robot][R_STATE] == "BLOCKED"


def test_a_helper_standing_at_an_incomplete_group_counts_as_stuck():
    # N = 3, o0 n = 2 and o1 n = 3 in subarea 0: robot 2 helps robot 1 and stands at o1 while
    # robots 0 and 1 wait: a real deadlock, which hcp declares; a helper on its way does not
    # count as stuck, nor does one at a complete group (it carries in this tick)
    system = TimedSystem(load("hcp"), 3)
    helping = ("HELPING", (), (1, 1), 1, (), None, (), (), 2, False, True, None)
    owner = ("WAITING", (), (1, 1), 1, (2,), None, (), (), 1, False, False, None)
    other = ("WAITING", (), (0, 0), 0, (), None, (), (), 0, False, False, None)

    def stuck(*robots):
        key = ((0, 0), (2, 3), robots, (False, False), (), ())
        return [system.stuck(key, r) for r in range(3)]

    assert stuck(other, owner, helping) == [True, True, True]  # 1 of 3 at o1
    on_its_way = (*helping[:10], False, *helping[11:])
    assert stuck(other, owner, on_its_way) == [True, True, False]
    assert stuck(other, owner, ("CARRYING", *helping[1:])) == [True, True, False]
    # o1 needing 2 (robot 1 arrived too): the helper's group is complete
    arrived = (*owner[:10], True, *owner[11:])
    key = ((0, 0), (2, 2), (other, arrived, helping), (False, False), (), ())
    assert not system.stuck(key, 2)


@pytest.mark.slow
def test_hcp_declares_the_deadlock_of_a_helper_standing_at_an_incomplete_group():
    # that scene explored (~92,000 states): hcp broadcasts blocked there with robot 2 standing
    # at o1 for robot 1, and no broadcast is early
    system = TimedSystem(load("hcp"), 3)
    graph = explore(system, [Scene(3, (0, 0), (2, 3))])
    stuck_helpers = [
        k for k, t in _blocked_steps(system, graph) if any(rk[R_STATE] == "HELPING" for rk in k[2])
    ]
    assert stuck_helpers  # hcp does declare with a helper standing at an incomplete group
    assert check(graph, system.behaviour) == []


def test_clocks_follow_their_definition_on_every_state_and_step():
    latency, wait, blocked, travel = 2, 5, 5, 2
    system = TimedSystem(load("hcp"), 2, False, latency, wait, blocked, travel)
    graph = explore(system, [Scene(2, (0, 1), (2, 2)), Scene(2, (0, 1), (1, 2))])
    timers = {s.name for s, row in system.protocol.table.items() if any(
        e.name in ("wait-timeout", "blocked-timeout") for e in row)}  # fmt: skip
    ticks = delivered = timeouts = waited_on = held_due = 0
    for key in graph.keys:
        clocks, raised, ages, journeys = key[5]
        assert len(ages) == len(key[4])
        for (_, _, q), a in zip(key[4], ages, strict=True):
            assert len(a) == len(q) and all(0 <= x <= latency for x in a)
            assert list(a) == sorted(a, reverse=True)  # FIFO: the oldest first
        for r, rk in enumerate(key[2]):
            assert 0 <= clocks[r] <= max(wait, blocked)
            if rk[R_STATE] not in timers:
                assert clocks[r] == 0
            assert 0 <= journeys[r] <= travel
        for t in system.successors(key):
            if t.what[0] == "tick":
                ticks += 1
                # time passes only when nothing is due
                assert all(a[0] < latency for a in ages)
                for r, rk in enumerate(key[2]):
                    name = {"WAITING": "wait-timeout", "BLOCKED": "blocked-timeout"}.get(
                        rk[R_STATE]
                    )
                    limit = wait if name == "wait-timeout" else blocked
                    # a BLOCKED robot with an offer out has no blocked-timeout rule whose
                    # guard passes (H16: no-offer-out): its timeout holds and fires nothing
                    held = name == "blocked-timeout" and rk[R_OFFERED] is not None
                    assert raised[r] or name is None or clocks[r] < limit or held
                    held_due += held and clocks[r] >= limit
                    assert journeys[r] < travel  # a journey ends by ``travel`` ticks
            elif t.what[0] == "msg":
                delivered += 1
                i = [(s, r) for s, r, _ in key[4]].index((t.what[1], t.what[2]))
                assert ages[i][0] == latency  # delivered exactly latency ticks after sending
            elif t.what[0] == "cond" and t.what[2] in ("wait-timeout", "blocked-timeout"):
                timeouts += 1
                limit = wait if t.what[2] == "wait-timeout" else blocked
                assert clocks[t.robot] >= limit and not raised[t.robot]
            if t.what[0] in ("cond", "sense"):
                # as in the env's tick: a robot's due messages come before its conditions and
                # its sensing
                due = [a for (_, r, _), a in zip(key[4], ages, strict=True) if r == t.robot]
                assert all(a[0] < latency for a in due)
                waited_on += any(a[0] == latency - 1 for a in due)
    assert ticks and delivered and timeouts and waited_on and held_due


def test_timed_arguments_are_checked():
    with pytest.raises(ValueError, match=r"blocked_timeout must be an int in 1\.\.16"):
        TimedSystem(load("hcp"), 2, blocked_timeout=0)
    with pytest.raises(ValueError, match=r"calm must name states of hcp"):
        TimedSystem(load("hcp"), 2, calm=("NAPPING",))

    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "protocols", "verify", "hcp", *args],
            capture_output=True, text=True, check=False, cwd=Path(__file__).resolve().parents[2],
        )  # fmt: skip

    wrong = run("--latency", "2")
    assert wrong.returncode == 2 and "--latency needs --timed" in wrong.stdout
    good = run("--robots", "2", "--objects", "1", "--timed")
    assert good.returncode == 0, good.stdout + good.stderr
    assert " timed: " in good.stdout and good.stdout.strip().endswith(": ok")


@pytest.mark.slow
def test_blocked_timeout_within_the_round_trip_declares_too_early():
    # N = 3, two n = 2 objects: a robot that times out asks isblocked; a carrier answers
    # notblocked. With blocked_timeout >= 2 x latency the answer comes first (no blocked
    # broadcast at all): at 2 x latency it arrives in the tick the timeout falls due, and a
    # robot handles its messages before its conditions, as in the env's tick; below, the
    # timeout may win; the variant that broadcasts at once is caught too.
    scene = Scene(3, (0, 1), (2, 2))
    good = TimedSystem(load("hcp"), 3, blocked_timeout=2)
    g = explore(good, [scene])
    assert check(g, good.behaviour) == []
    asks = [t for k in g.keys for t in good.successors(k) if t.what[0] == "cond"]
    assert any(t.what[2] == "wait-timeout" and t.sent for t in asks)  # not vacuous
    early = TimedSystem(load("hcp"), 3, blocked_timeout=1)
    g2 = explore(early, [scene])
    assert [f.prop for f in check(g2, early.behaviour)] == ["early-blocked"]
    at_once = TimedSystem(load(EARLY), 3)
    g3 = explore(at_once, [scene])
    assert [f.prop for f in check(g3, at_once.behaviour)] == ["early-blocked"]


@pytest.mark.slow
def test_a_rejected_offer_is_answered_before_the_next_blocked_timeout():
    # N = 3, M = 3 (o0, o1 n = 2 in subarea 0, o2 n = 2 in subarea 1; ~600,000 states, ~90 s):
    # robot 2's blocked timeout falls due in the tick robot 0's reject of its offer arrives.
    # Handling the reject first (the env's order) keeps hcp clean at blocked_timeout 3; a
    # model that let the timeout go first reported an early broadcast here.
    verdict = verify(
        load("hcp"), robots=3, objects=3, n_max=2, timed={}, scene=[(0, 2), (0, 2), (1, 2)]
    )
    assert verdict.findings == [] and not verdict.truncated


@pytest.mark.slow
def test_a_helper_on_its_way_answers_so_no_deadlock_is_declared(tmp_path):
    # N = 3, o0 n = 1, o1 and o2 n = 2, all in subarea 0 (~240,000 states, ~25 s each):
    # robot 0 delivers o0 and helps robot 1; robot 2, whom nobody can help yet, times out.
    # Robot 0 answers its isblocked on the way, or at o1 once the group is complete (X18), so
    # hcp is clean. Without X18 (H14 keeps every HELPING robot silent) robot 2 broadcasts
    # blocked while robots 0 and 1 are about to carry o1.
    scene = [(0, 1), (0, 2), (0, 2)]
    verdict = verify(load("hcp"), robots=3, objects=3, n_max=2, timed={}, scene=scene)
    assert verdict.findings == [] and not verdict.truncated
    x18 = "  X18: (HELPING, R-isblocked, S-notblocked, -) if not-waiting-at-job\n"
    without = _hcp_edited(tmp_path, "hcp-without-x18.ost", {x18: ""})
    verdict = verify(load(without), robots=3, objects=3, n_max=2, timed={}, scene=scene)
    assert [f.prop for f in verdict.findings] == ["early-blocked"]
    assert "C-blocked-timeout" in verdict.reports[0].strip().splitlines()[-1]


def test_each_progress_line_says_its_scenes_verdict():
    lines: list[str] = []
    verdict = verify(
        load("hcp-literal"), robots=2, objects=2, n_max=2, timed={}, progress=lines.append
    )
    plan, *lines = lines
    assert plan == "hcp-literal: 10 of 10 scenes to explore"
    assert len(lines) == verdict.scenes == 10
    failing = [line for line in lines if line.endswith(": FAIL: completion, progress")]
    assert failing and len(failing) < len(lines)  # some scenes fail, the others say ok
    assert all(line.endswith((": ok", ": FAIL: completion, progress")) for line in lines)


OWNER_SCENE = Scene(3, (0, 1), (2, 2))  # two n = 2 objects, in subareas 0 and 1


def _hcp_without_x19(tmp_path: Path) -> Path:
    """hcp with H13 unguarded and without X19 (``variants.WITHOUT_X19``)."""
    path = tmp_path / "hcp-without-x19.ost"
    path.write_text(WITHOUT_X19.text((shipped_dir() / "hcp.ost").read_text()))
    return path


def test_an_owner_on_its_way_past_its_wait_leaves_an_isblocked_unanswered_without_x19(tmp_path):
    # journeys longer than the wait (travel 8, wait 6): robot 0 times out while the owner of
    # the other n = 2 object is still on its way to it (WAITING, not arrived) and its helper
    # stands there; nobody answers, the group then completes and carries, and robot 0 declares.
    # hcp's X19 has the owner on its way answer (and H13's guard keeps it from timing out
    # before it stands at its object): the same prefix of hcp's states has no such finding.
    system = TimedSystem(load(_hcp_without_x19(tmp_path)), 3, travel=8)
    graph = explore(system, [OWNER_SCENE], limit=100_000)  # the finding lies at depth 26
    found = [f for f in check(graph, system.behaviour) if f.prop == "early-blocked"]
    assert found and "CARRYING" in found[0].message
    hops = [*path_to(graph, found[0].state), (found[0].state, found[0].step)]
    steps = [(graph.keys[a], list(system.successors(graph.keys[a]))[k]) for a, k in hops]
    timeouts = [(key, t) for key, t in steps if any(f.rule == "H13" for f in t.firings)]
    assert timeouts
    key, t = timeouts[-1]
    on_its_way = [
        r
        for r, rk in enumerate(key[2])
        if r != t.robot and rk[R_STATE] == "WAITING" and not rk[R_ARRIVED]
    ]
    assert on_its_way  # an owner that has not reached its own object
    last_key, last = steps[-1]
    assert "blocked" in {m[0] for m in last.sent}
    assert "CARRYING" in {rk[R_STATE] for rk in last_key[2]}
    hcp = TimedSystem(load("hcp"), 3, travel=8)
    prefix = explore(hcp, [OWNER_SCENE], limit=100_000)
    assert [f for f in check(prefix, hcp.behaviour) if f.prop == "early-blocked"] == []
    default = TimedSystem(load("hcp"), 3)
    assert check(explore(default, [OWNER_SCENE]), default.behaviour) == []


@pytest.mark.slow
def test_hcp_is_clean_where_journeys_outlast_the_wait():
    # the scene above explored to the end at travel 8, wait 6 (1,339,168 states, ~2 min)
    verdict = verify(
        load("hcp"), robots=3, objects=2, n_max=2, timed={"travel": 8}, scene=[(0, 2), (1, 2)]
    )
    assert verdict.findings == [] and not verdict.truncated
