"""Issue 12: ``verify --timed --any-timing``: every timeout above the round trip and every
journey length at once. The claim is that each exact timing's runs are runs of it; that is
checked step by step against the exact timed model (a simulation, brute force over every
state and step of several timings), and a defect that the default timing does not show but a
chosen one did is found without choosing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from variants import WITHOUT_OFFER_GUARDS, WITHOUT_X19

from protocols import load
from protocols.loader import shipped_dir
from protocols.verify.counterexample import path_to
from protocols.verify.explore import explore
from protocols.verify.model import TIMEOUTS, Key
from protocols.verify.properties import check
from protocols.verify.run import verify
from protocols.verify.step import R_ARRIVED, R_STATE
from protocols.verify.timed import TimedSystem
from protocols.verify.world import Scene

FIXTURES = Path(__file__).resolve().parent / "fixtures"
TWO = Scene(2, (0, 1), (2, 2))  # N = 2, an n = 2 object in each subarea
OWNER_SCENE = Scene(3, (0, 1), (2, 2))  # N = 3, the same two objects


def _abstract(key: Key, cap: int) -> Key:
    """An exact timed key as the any-timing model holds it: clocks capped at its one timeout,
    journeys not counted."""
    clocks, raised, ages, journeys = key[5]
    capped = tuple(min(c, cap) for c in clocks)
    return (*key[:5], (capped, raised, ages, (0,) * len(journeys)))


@pytest.mark.parametrize(
    "latency, wait, blocked, travel",
    [(1, 6, 3, 2), (1, 3, 5, 8), (1, 4, 3, 1), (2, 5, 7, 3)],
)
def test_every_exact_timing_is_a_run_of_any_timing(latency, wait, blocked, travel):
    exact = TimedSystem(load("hcp"), 2, False, latency, wait, blocked, travel)
    anyt = TimedSystem(load("hcp"), 2, latency=latency, any_timing=True)
    cap = 2 * latency + 1
    assert anyt.cap == cap
    g = explore(exact, [TWO])
    assert not g.truncated
    seen: dict[Key, set[Key]] = {}
    matched = 0
    for key in g.keys:
        a = _abstract(key, cap)
        if a not in seen:
            seen[a] = {t.key for t in anyt.successors(a)}
        for t in exact.successors(key):
            b = _abstract(t.key, cap)
            # each exact step is an any-timing step, or (a tick past the cap, or of a journey)
            # leaves the any-timing state as it was
            assert b in seen[a] or b == a, (t.what, a, b)
            matched += b in seen[a]
    assert matched > len(g.keys)  # not vacuous


def test_a_due_timeout_may_wait_and_a_journey_may_last():
    system = TimedSystem(load("hcp"), 2, any_timing=True)
    g = explore(system, [TWO])
    postponed = journeys = 0
    for key in g.keys:
        steps = list(system.successors(key))
        kinds = {t.what[0] for t in steps}
        timeout = any(t.what[0] == "cond" and t.what[2] in TIMEOUTS for t in steps)
        postponed += timeout and "tick" in kinds
        journeys += "arrive" in kinds and "tick" in kinds
        assert all(j == 0 for j in key[5][3])  # journey lengths are not counted
        assert all(c <= 3 for c in key[5][0])  # clocks capped at 2 x latency + 1
    assert postponed and journeys
    assert check(g, system.behaviour) == []


def test_known_bad_variants_fail_under_any_timing():
    def props(script: str | Path, calm: tuple[str, ...] = ("WAITING", "BLOCKED")) -> list[str]:
        system = TimedSystem(load(script), 2, calm=calm, any_timing=True)
        return [f.prop for f in check(explore(system, [TWO]), system.behaviour)]

    assert props("hcp-literal") == ["completion", "progress"]
    assert props("hcp-no-deadlock-handling", ("WAITING",)) == ["deadlock", "completion"]
    assert props(FIXTURES / "hcp-early-blocked.ost") == ["early-blocked"]
    assert props("hcp") == []


def test_a_defect_one_timing_hid_is_found_without_choosing_a_timing(tmp_path):
    # without X19 an owner still on its way to its object times out, and nobody answers the
    # isblocked of a robot that timed out while the other group forms: it then broadcasts
    # blocked while that group is about to carry. The default exact timing (journeys within 2
    # ticks, wait 6) does not show it; journeys longer than the wait (travel 8) did. Any
    # timing shows it with nothing chosen.
    path = tmp_path / "hcp-without-x19.ost"
    path.write_text(WITHOUT_X19.text((shipped_dir() / "hcp.ost").read_text()))
    default = TimedSystem(load(path), 3)
    assert check(explore(default, [OWNER_SCENE]), default.behaviour) == []
    system = TimedSystem(load(path), 3, any_timing=True)
    g = explore(system, [OWNER_SCENE], limit=60_000)
    found = [f for f in check(g, system.behaviour) if f.prop == "early-blocked"]
    assert found
    hops = [*path_to(g, found[0].state), (found[0].state, found[0].step)]
    steps = [(g.keys[a], list(system.successors(g.keys[a]))[k]) for a, k in hops]
    timeouts = [(key, t) for key, t in steps if any(f.rule == "H13" for f in t.firings)]
    # the wait that expired while an owner was on its way to its own object
    assert any(
        r != t.robot and rk[R_STATE] == "WAITING" and not rk[R_ARRIVED]
        for key, t in timeouts
        for r, rk in enumerate(key[2])
    )
    assert "blocked" in {m[0] for m in steps[-1][1].sent}


@pytest.mark.slow
def test_hcp_is_clean_under_any_timing_where_x19_answers():
    # the scene above explored to the end (244,976 states, ~35 s)
    verdict = verify(
        load("hcp"), robots=3, objects=2, n_max=2, timed={"any_timing": True},
        scene=[(0, 2), (1, 2)],
    )  # fmt: skip
    assert verdict.findings == [] and not verdict.truncated and verdict.states == 244_976


def test_any_timing_arguments_are_checked():
    with pytest.raises(ValueError, match=r"any_timing covers every .* \(got wait_timeout\)"):
        TimedSystem(load("hcp"), 2, wait_timeout=5, any_timing=True)
    with pytest.raises(ValueError, match=r"any_timing must be a bool"):
        TimedSystem(load("hcp"), 2, any_timing="yes")  # type: ignore[arg-type]

    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "protocols", "verify", "hcp", *args],
            capture_output=True, text=True, check=False, cwd=Path(__file__).resolve().parents[2],
        )  # fmt: skip

    alone = run("--any-timing")
    assert alone.returncode == 2 and "--any-timing needs --timed" in alone.stdout
    both = run("--timed", "--any-timing", "--travel", "3")
    assert both.returncode == 2 and "(got travel)" in both.stdout
    good = run("--robots", "2", "--objects", "1", "--timed", "--any-timing")
    assert good.returncode == 0, good.stdout + good.stderr
    assert " timed, any timing: " in good.stdout and good.stdout.strip().endswith(": ok")


def test_a_timed_finding_is_replayed_with_the_timing_it_was_found_with(monkeypatch, tmp_path):
    import ost_env.replay
    from protocols.verify.run import replay_gifs

    seen: list[dict[str, int] | None] = []
    real = ost_env.replay.OSTParallelEnv

    def env(**config):  # type: ignore[no-untyped-def]
        made = real(**config)
        seen.append({k: getattr(made.config, k) for k in ("latency", "wait_timeout")})
        return made

    monkeypatch.setattr(ost_env.replay, "OSTParallelEnv", env)
    anyt = verify(load("hcp-literal"), 2, 2, 2, timed={"any_timing": True}, scene=[(0, 2), (1, 2)])
    assert anyt.timing == {"latency": 1, "wait_timeout": 3, "blocked_timeout": 3}
    # the exact variant accepts a blocked timeout the env refuses: the env keeps its own
    exact = verify(load("hcp-literal"), 2, 2, 2, timed={"blocked_timeout": 2})
    assert exact.timing == {"latency": 1, "wait_timeout": 6}
    assert verify(load("hcp"), 1, 1, 1).timing is None
    lines = replay_gifs(anyt, "hcp-literal", tmp_path)
    assert len(lines) == len(anyt.findings) == 2
    assert seen == [{"latency": 1, "wait_timeout": 3}] * 2


@pytest.mark.slow
def test_any_timing_finds_a_blocked_robot_offering_help_to_two_owners(tmp_path):
    # N = 3, three n = 2 objects in subarea 0 (explored whole: 862,056 states, ~1 min; the
    # exploration that renames no object, 4,921,687 states, gives the same six findings), hcp
    # without its offer guards: robots 1 and 2 time out first, robot 0 later (each timeout its
    # own length); robot 2, BLOCKED, answers robot 1's blocked broadcast with a reply to robot
    # 1 and then its own with a reply to robot 0, whose isblocked came in between; robots 0 and
    # 1, back in WAITING, both accept it, and what follows deadlocks. The exact timing (6, 3,
    # journeys <= 2; and 3, 3) has no such state: every robot's timeouts have one length
    # there. hcp, whose BLOCKED robot with an offer out holds it until answered, is clean on
    # the whole scene (612,061 states).
    scene = [(0, 2), (0, 2), (0, 2)]
    path = tmp_path / "hcp-double-offer.ost"
    path.write_text(WITHOUT_OFFER_GUARDS.text((shipped_dir() / "hcp.ost").read_text()))
    verdict = verify(
        load(path), robots=3, objects=3, n_max=2, limit=2_000_000,
        timed={"any_timing": True}, scene=scene,
    )  # fmt: skip
    assert not verdict.truncated
    assert [f.prop for f in verdict.findings] == [
        "safety", "deadlock", "completion", "progress", "unanswered", "early-blocked"
    ]  # fmt: skip
    assert verdict.findings[0].message == "robot 2 is a partner of 0 and 1"
    replies = [
        r for r in verdict.traces[0]
        if r.get("type") == "rule" and r["robot"] == 2 and r["rule"] == "H17"
    ]  # fmt: skip
    assert len(replies) == 2 and all(r["state"] == r["next_state"] == "BLOCKED" for r in replies)
    fixed = verify(
        load("hcp"), robots=3, objects=3, n_max=2, limit=2_000_000,
        timed={"any_timing": True}, scene=scene,
    )  # fmt: skip
    assert fixed.findings == [] and not fixed.truncated and fixed.states == 612_061
