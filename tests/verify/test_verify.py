"""Issue 12: ``protocols verify`` finds the known defects of the literal rules, passes hcp, and
its witnesses are what they claim (checked on the witness state itself, not by the verifier)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from fairness import unfair_classes

from ost_env.message_schedule import MessageSchedule
from protocols import load
from protocols.verify.counterexample import finders, records, trace
from protocols.verify.explore import explore, scenes
from protocols.verify.model import R_JOB, R_OFFERED, R_STATE, System
from protocols.verify.properties import check
from protocols.verify.run import MAX_LIMIT, verify, write_traces
from protocols.verify.world import Scene

FIXTURES = Path(__file__).resolve().parent / "fixtures"
NO_LATE_REJECT = FIXTURES / "hcp-no-late-reject.ost"
LATE_TRACE = FIXTURES / "hcp-no-late-reject-unanswered.jsonl"  # its verify counterexample


def test_no_deadlock_handling_deadlocks_with_two_robots_and_two_n2_objects():
    verdict = verify(load("hcp-no-deadlock-handling"), robots=2, objects=2, n_max=2)
    props = [f.prop for f in verdict.findings]
    assert "deadlock" in props
    finding = verdict.findings[props.index("deadlock")]
    key = verdict.graph.keys[finding.state]
    # the witness itself: both robots WAITING, each on its own object that needs 2, and no
    # message in flight: nobody can ever help
    robots = key[2]
    assert [rk[R_STATE] for rk in robots] == ["WAITING", "WAITING"]
    assert sorted(rk[R_JOB][0] for rk in robots) == [0, 1]
    assert all(rk[R_JOB][1] == r for r, rk in enumerate(robots))
    assert key[1] == (2, 2) and key[4] == () and not any(key[3])
    # and the real engine has nothing to fire there
    system = System(load("hcp-no-deadlock-handling"), 2)
    assert [t for t in system.successors(key) if system.canonical(t.key) != key] == []
    assert "| 1 | 0 | SEARCHING | D-large-object" in verdict.reports[props.index("deadlock")]


@pytest.fixture(scope="module")
def literal_twin():
    """hcp-literal explored on the twin deadlock's scene: two n = 2 objects, one in each
    subarea (~10 s)."""
    system = System(load("hcp-literal"), 2)
    graph = explore(system, [Scene(2, (0, 1), (2, 2))])
    return system, graph, check(graph, system.behaviour)


def test_literal_h14_lets_two_blocked_robots_free_each_other_forever(literal_twin):
    system, graph, findings = literal_twin
    # both robots can time out in one tick and then answer each other's isblocked forever:
    # completion is lost (the cycle is all that remains), not just postponed
    assert [f.prop for f in findings] == ["completion", "progress"]
    findings = findings[1:]
    _, steps, cycle_from = trace(system, graph, findings[0])
    cycle = [f for s in steps[cycle_from:] for f in s.transition.firings]
    # defect 1: inside the cycle a BLOCKED robot answers isblocked (literal H14) and a
    # BLOCKED robot is sent back to WAITING by that notblocked (H15); nothing is delivered
    assert any(f.rule == "H14" and f.state == "BLOCKED" for f in cycle)
    assert any(f.rule == "H15" for f in cycle)
    assert not any(s.transition.cls[0] == "transport" for s in steps[cycle_from:])
    # a strongly fair run can follow it: each class enabled on it is taken on it
    assert unfair_classes(system, graph, findings[0]) == set()
    # the cycle closes: replaying it from its first state comes back to that state
    first = graph.keys[findings[0].cycle[0]]
    assert findings[0].cycle[-1] == findings[0].cycle[0] and len(findings[0].cycle) > 2
    assert system.canonical(first) == first


def test_the_literal_cycle_replays_in_the_env(tmp_path, literal_twin):
    from ost_env.replay import replay

    system, graph, findings = literal_twin
    finding = next(f for f in findings if f.prop == "progress")
    scene, steps, _ = trace(system, graph, finding)
    gif = tmp_path / "literal.gif"
    schedule = MessageSchedule.from_records(records("hcp-literal", scene, steps))
    record = replay(
        "hcp-literal", 2, finders(scene, steps), [2, 2], gif, 2000, every=100, schedule=schedule
    )
    # in the env too: both robots time out, answer each other notblocked, wait again; nothing
    # is ever delivered
    assert not record["completed"] and record["delivered"] == 0
    assert set(record["final_states"]) <= {"WAITING", "BLOCKED"}
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")


@pytest.mark.slow
def test_without_the_late_reply_rejection_a_replier_waits_forever():
    verdict = verify(load(NO_LATE_REJECT), robots=3, objects=1, n_max=2)  # ~3 min
    assert [f.prop for f in verdict.findings] == ["unanswered"]
    # the trace the fast replay test plays is this counterexample's
    stored = [json.loads(line) for line in LATE_TRACE.read_text().splitlines()]
    assert json.loads(json.dumps(verdict.traces[0])) == stored
    key = verdict.graph.keys[verdict.findings[0].state]
    standing = [rk for rk in key[2] if rk[R_STATE] in ("S-REPLY", "R-REPLY", "I-REPLY")]
    assert len(standing) == 1 and standing[0][R_OFFERED] is not None
    assert all(key[3])  # the object was delivered without it: nothing will ever answer
    assert "no rule there, dropped" in verdict.reports[0]


@pytest.mark.parametrize(("robots", "objects", "n_max"), [(1, 2, 1), (2, 1, 2), (3, 1, 1)])
def test_hcp_verifies_clean_on_small_scenes(robots, objects, n_max):
    verdict = verify(load("hcp"), robots=robots, objects=objects, n_max=n_max)
    assert verdict.findings == [] and verdict.ok, verdict.summary()
    assert len(verdict.graph.keys) > len(verdict.graph.initial)


@pytest.mark.slow
@pytest.mark.parametrize(("robots", "objects", "n_max"), [(2, 2, 2), (3, 1, 3), (2, 3, 2)])
def test_hcp_verifies_clean_on_the_readme_sizes(robots, objects, n_max):
    # the largest take ~4-6 min cpu each (3,902,064 and 3,386,698 states, X19 included)
    verdict = verify(load("hcp"), robots=robots, objects=objects, n_max=n_max, limit=4_000_000)
    assert verdict.ok, verdict.summary()


@pytest.mark.slow
@pytest.mark.parametrize(("robots", "objects", "n_max"), [(3, 2, 3), (2, 3, 2)])
def test_hcp_verifies_clean_timed_on_the_readme_sizes(robots, objects, n_max):
    # every property, early-blocked included; N = 3, M = 2, n <= 3 is 2.4 million states (~4-6 min)
    verdict = verify(
        load("hcp"), robots=robots, objects=objects, n_max=n_max, limit=4_000_000, timed={}
    )
    assert verdict.ok and not verdict.incomplete, verdict.summary()


def test_symmetry_reduction_merges_exactly_the_renamings():
    # independent oracle: explore without reduction, then rename every state both ways
    script = load("hcp-no-deadlock-handling")
    full = System(script, 2, symmetry="none")
    g_full = explore(full, scenes(2, 1, 2))
    by_rank = System(script, 2)
    by_min = System(script, 2, symmetry="min")
    g_rank = explore(by_rank, scenes(2, 1, 2))
    g_min = explore(by_min, scenes(2, 1, 2))
    assert {by_rank.canonical(k) for k in g_full.keys} == set(g_rank.keys)
    assert len({by_min.canonical(k) for k in g_full.keys}) == len(g_min.keys) == len(g_rank.keys)
    assert len(g_full.keys) > len(g_rank.keys)  # it does reduce
    verdicts = [[f.prop for f in check(g, full.behaviour)] for g in (g_full, g_rank)]
    assert verdicts[0] == verdicts[1]


def test_counterexample_is_written_in_the_env_trace_format(tmp_path):
    verdict = verify(load("hcp-no-deadlock-handling"), robots=2, objects=2, n_max=2)
    paths = write_traces(verdict, tmp_path)
    assert [p.name for p in paths] == [
        f"hcp-no-deadlock-handling-{f.prop}.jsonl" for f in verdict.findings
    ]
    lines = [json.loads(line) for line in paths[0].read_text().splitlines()]
    assert lines[0]["type"] == "header" and lines[0]["script"] == "hcp-no-deadlock-handling"
    rules = [r for r in lines if r["type"] == "rule"]
    messages = [r for r in lines if r["type"] == "message"]
    assert {"tick", "robot", "module", "state", "event", "action", "next_state", "rule"} <= set(
        rules[0]
    )
    assert [r["rule"] for r in rules].count("H1") == 2  # both robots found their object
    assert {m["kind"] for m in messages} == {"help"}
    ticks = [r["tick"] for r in lines[1:]]
    assert ticks == sorted(ticks)
    # each delivery names a message sent before it, with its sender, receiver and kind, and
    # is followed by the rule it fired (both help requests are enqueued: H7)
    deliveries = [(k, r) for k, r in enumerate(lines) if r["type"] == "delivery"]
    assert len(deliveries) == 2
    for k, d in deliveries:
        sent = next(m for m in lines[:k] if m["type"] == "message" and m["id"] == d["id"])
        assert (sent["sender"], sent["receiver"], sent["kind"]) == (
            d["sender"], d["receiver"], d["kind"]
        )  # fmt: skip
        assert lines[k + 1]["rule"] == "H7" and lines[k + 1]["robot"] == d["receiver"]
        assert d["fate"] == "handled"


def test_verify_validates_its_sizes():
    script = load("hcp")
    with pytest.raises(ValueError, match=r"robots must be an int in 1\.\.4"):
        verify(script, robots=5)
    with pytest.raises(ValueError, match=r"n_max \(3\) must not exceed robots \(2\)"):
        verify(script, robots=2, n_max=3)


def run(*args: str) -> subprocess.CompletedProcess[str]:
    """``python -m protocols verify ARGS`` from the repository root."""
    return subprocess.run(
        [sys.executable, "-m", "protocols", "verify", *args],
        capture_output=True, text=True, check=False, cwd=Path(__file__).resolve().parents[2],
    )  # fmt: skip


def test_cli_exit_codes():
    good = run("hcp", "--robots", "2", "--objects", "1", "--n-max", "2")
    assert good.returncode == 0, good.stdout + good.stderr
    assert good.stdout.strip().splitlines()[-1].endswith(": ok")
    bad = run("hcp-no-deadlock-handling", "--robots", "2", "--objects", "2", "--n-max", "2")
    assert bad.returncode == 1
    assert "FAIL: deadlock, completion" in bad.stdout
    wrong = run("hcp", "--robots", "9")
    assert wrong.returncode == 2 and "robots must be an int in 1..4" in wrong.stdout


def test_the_deadlock_counterexample_replays_in_the_env(tmp_path):
    from ost_env.replay import replay

    verdict = verify(load("hcp-no-deadlock-handling"), robots=2, objects=2, n_max=2)
    config = verdict.traces[0][0]["config"]
    # two n = 2 objects, each found by another robot (one across its subarea's border)
    assert [n for _, n in config["objects"]] == [2, 2] and config["finders"] == [0, 1]
    gif = tmp_path / "deadlock.gif"
    schedule = MessageSchedule.from_records(verdict.traces[0])
    # each help request reaches a robot that is WAITING on its own object already
    assert schedule.after == {(0, 1): (1,), (1, 0): (1,)}
    record = replay(
        "hcp-no-deadlock-handling", 2, config["finders"], [2, 2], gif, 400, schedule=schedule
    )
    # the env ends where the trace ends: both WAITING, nothing delivered, nothing held back
    assert not record["completed"] and record["delivered"] == 0
    assert record["final_states"] == ["WAITING", "WAITING"] and record["held_messages"] == 0
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")


@pytest.mark.parametrize(("script", "stranded"), [(NO_LATE_REJECT, True), ("hcp", False)])
def test_the_late_reply_counterexample_replays_in_the_env(tmp_path, script, stranded):
    """The verifier's trace (N = 3, one n = 2 object): robot 0 asks for help, robots 1 and 2
    reply, robot 0 takes robot 2; robot 1's reply reaches robot 0 when it is CARRYING. Played
    in the env with the trace's message order (robot 1's reply held until robot 0 has changed
    state twice): without X10 robot 0 drops it and robot 1 is still in S-REPLY when the episode
    ends, no message on its way to it; hcp rejects it and robot 1 goes back to searching."""
    from ost_env.replay import replay

    trace_records = [json.loads(line) for line in LATE_TRACE.read_text().splitlines()]
    config = trace_records[0]["config"]
    assert config["finders"] == [0] and config["objects"] == [[0, 2]]
    schedule = MessageSchedule.from_records(trace_records)
    assert schedule.after[(1, 0)] == (2,)  # robot 1's reply: after WAITING and CARRYING
    gif = tmp_path / "late.gif"
    record = replay(str(script), 3, [0], [2], gif, 1500, every=50, schedule=schedule)
    assert record["completed"] and record["held_messages"] == 0
    replier = record["final_states"][1]
    assert (replier == "S-REPLY") is stranded
    if not stranded:
        assert replier == "SEARCHING"
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")


@pytest.mark.parametrize(("script", "stranded"), [(NO_LATE_REJECT, True), ("hcp", False)])
def test_a_late_reply_strands_its_sender_in_the_env_without_x10(tmp_path, script, stranded):
    """With the env's own message timing (no schedule) the defect shows when the late
    replier was carrying: robot 2 picks up a small
    object, defers robot 0's help request (H7), replies after its delivery, and that reply
    reaches robot 0 in CARRYING. Without X10 it is dropped and robot 2 stands in R-REPLY for
    good (its second object is never found); hcp rejects it and the episode completes."""
    from ost_env.replay import replay

    gif = tmp_path / "late-reply.gif"
    record = replay(str(script), 3, [0, 2, 2], [2, 1, 1], gif, max_cycles=1500, every=50)
    if stranded:
        assert not record["completed"] and record["delivered"] == 2
        assert record["final_states"][2] == "R-REPLY"
    else:
        assert record["completed"] and record["delivered"] == 3
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")


def test_a_scene_past_the_state_limit_is_left_unfinished_and_the_others_are_explored():
    limit = 5_000
    verdict = verify(load("hcp"), robots=2, objects=2, n_max=2, limit=limit)
    # the oracle: each scene explored alone without a limit
    system = System(load("hcp"), 2)
    sizes = {str(s): len(explore(system, [s], 10**7).keys) for s in scenes(2, 2, 2)}
    assert verdict.scenes == len(sizes) == 10
    assert verdict.incomplete == [s for s, n in sizes.items() if n > limit]
    assert len(verdict.incomplete) == 3 and not verdict.ok
    # an unfinished scene's frontier has no successors yet: no deadlock, completion or
    # unanswered finding comes from it
    assert verdict.findings == []
    stopped = [explore(system, [s], limit) for s in scenes(2, 2, 2) if sizes[str(s)] > limit]
    assert verdict.complete_depth == min(g.complete_depth for g in stopped) > 0
    assert (
        f"INCOMPLETE (3 of 10 scenes passed the state limit, each explored whole to depth "
        f"{verdict.complete_depth} or more; the others: ok)"
    ) in verdict.summary()
    for bad in (0, MAX_LIMIT + 1):
        with pytest.raises(ValueError, match=r"limit must be an int in 1\.\.2,147,418,111"):
            verify(load("hcp"), limit=bad)


def test_a_stopped_scene_is_explored_whole_to_its_complete_depth():
    system = System(load("hcp"), 2)
    scene = Scene(2, (0, 0), (2, 2))
    g = explore(system, [scene], 3_000)
    full = explore(system, [scene], 10**7)  # the oracle: the scene explored to the end
    assert (
        g.truncated
        and not full.truncated
        and full.complete_depth == max(full.depth(i) for i in range(len(full.keys)))
    )
    d = g.complete_depth
    deep = [g.depth(i) for i in range(len(g.keys))]  # shortest paths (breadth-first parents)
    assert d > 0 and all(i < g.expanded for i, k in enumerate(deep) if k <= d)
    assert any(i >= g.expanded for i, k in enumerate(deep) if k == d + 1)  # d + 1 is not whole
    assert g.levels == [deep.index(k) for k in range(max(deep) + 1)]
    # within d + 1 steps the stopped scene holds the same states as the whole one, and every
    # state within d steps has all its successors
    within = {g.keys[i] for i, k in enumerate(deep) if k <= d + 1}
    assert within == {full.keys[i] for i in range(len(full.keys)) if full.depth(i) <= d + 1}
    for i, k in enumerate(deep):
        if k <= d:
            j = full.find(g.keys[i])
            assert j is not None
            assert {g.keys[t] for t in g.targets(i)} == {full.keys[t] for t in full.targets(j)}


def test_a_deadlock_among_the_expanded_states_of_a_stopped_scene_is_reported():
    script = load("hcp-no-deadlock-handling")  # deadlocks at depth 6 of this 642-state scene
    verdict = verify(script, robots=2, objects=2, n_max=2, scene=[(0, 2), (1, 2)], limit=300)
    assert verdict.truncated and verdict.complete_depth is not None
    assert verdict.complete_depth >= 6
    assert [f.prop for f in verdict.findings] == ["deadlock"]  # completion needs the whole graph
    whole = verify(script, robots=2, objects=2, n_max=2, scene=[(0, 2), (1, 2)])
    assert whole.reports[0] == verdict.reports[0]  # the same shortest trace


def test_one_scene_can_be_verified_alone():
    verdict = verify(
        load("hcp-no-deadlock-handling"), robots=2, objects=2, n_max=2, scene=[(1, 2), (0, 2)]
    )
    assert verdict.scenes == 1 and [f.prop for f in verdict.findings] == ["deadlock", "completion"]
    assert verdict.traces[0][0]["config"]["objects"] == [(0, 2), (1, 2)]  # listed as scenes()
    clean = verify(load("hcp-no-deadlock-handling"), robots=2, objects=2, scene=[(0, 1), (1, 2)])
    assert clean.ok and clean.scenes == 1
    script = load("hcp")
    for bad, match in [
        ([(0, 2)], "the scene has 1 objects, but objects=2"),
        ([(0, 2), (2, 1)], r"subarea 0\.\.1, n 1\.\.2"),
        ([(0, 2), (1, 3)], r"subarea 0\.\.1, n 1\.\.2"),
        ([(0, 2), (True, 1)], "got \\(True, 1\\)"),
    ]:
        with pytest.raises(ValueError, match=match):
            verify(script, robots=2, objects=2, n_max=2, scene=bad)


def test_several_chosen_scenes_are_verified_as_each_alone():
    script = load("hcp-no-deadlock-handling")
    chosen = [[(0, 1), (1, 2)], [(1, 2), (0, 2)]]  # clean; deadlocks
    both = verify(script, robots=2, objects=2, n_max=2, scene_list=chosen)
    alone = [verify(script, robots=2, objects=2, n_max=2, scene=one) for one in chosen]
    assert both.scenes == 2 and both.states == alone[0].states + alone[1].states
    assert both.findings == alone[1].findings and both.reports == alone[1].reports
    assert [f.prop for f in both.findings] == ["deadlock", "completion"]
    everything = verify(script, robots=2, objects=2, n_max=2)
    assert both.states < everything.states and everything.scenes == 10
    for bad, match in [
        ([], "scene_list must be a non-empty list of scenes"),
        ([[(0, 2), (1, 2)], [(1, 2), (0, 2)]], "holds the scene N=2; o0: n=2 in subarea 0, "),
        ([[(0, 2), (1, 2)], [(0, 2)]], "the scene has 1 objects, but objects=2"),
    ]:
        with pytest.raises(ValueError, match=match):
            verify(script, robots=2, objects=2, n_max=2, scene_list=bad)
    with pytest.raises(ValueError, match="give scene or scene_list, not both"):
        verify(script, robots=2, objects=2, n_max=2, scene=chosen[0], scene_list=chosen)


def test_cli_scene_option():
    one = run("hcp-no-deadlock-handling", "--scene", "0:2,1:2")
    assert one.returncode == 1, one.stdout + one.stderr
    assert (
        one.stdout.strip().splitlines()[-1].startswith("hcp-no-deadlock-handling: N=2 M=2 n<=2: ")
        and "in 1 scenes" in one.stdout
    )
    bad = run("hcp", "--scene", "0-2")
    assert bad.returncode == 2 and "--scene takes subarea:n per object" in bad.stdout
    two = run("hcp-no-deadlock-handling", "--scene", "0:1,1:2", "--scene", "0:2,1:2")
    assert two.returncode == 1, two.stdout + two.stderr
    last = two.stdout.strip().splitlines()[-1]
    assert last.startswith("hcp-no-deadlock-handling: N=2 M=2 n<=2: ") and "in 2 scenes" in last
    assert "FAIL: deadlock, completion" in last
    mixed = run("hcp", "--scene", "0:1,1:2", "--scene", "0:1")
    assert mixed.returncode == 2 and "the scene has 1 objects, but objects=2" in mixed.stdout


def test_worker_processes_give_the_same_verdict():
    script = load("hcp-no-deadlock-handling")
    one, two = (verify(script, robots=2, objects=2, n_max=2, jobs=j) for j in (1, 2))
    assert [f.prop for f in two.findings] == [f.prop for f in one.findings]
    assert two.findings == one.findings and two.states == one.states == 3648
    assert two.reports == one.reports and two.traces == one.traces
    assert one.graphs and not two.graphs  # the graphs stay in the workers
    hcp = load("hcp")
    capped = [verify(hcp, robots=2, objects=2, n_max=2, limit=5_000, jobs=j) for j in (1, 2)]
    assert capped[0].incomplete == capped[1].incomplete and len(capped[0].incomplete) == 3
    assert capped[0].states == capped[1].states
    with pytest.raises(ValueError, match="jobs must be an int >= 1"):
        verify(hcp, jobs=0)


def _children(pid: int) -> set[int]:
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue  # the process ended while it was read
        if int(fields[1]) == pid:
            out.add(int(stat.parent.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_workers_exit_when_the_verifier_is_killed():
    import signal
    import time

    args = ["verify", "hcp", "--robots", "3", "--objects", "1", "--n-max", "2", "--jobs", "2"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "protocols", *args],
        cwd=Path(__file__).resolve().parents[2],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        while len(_children(proc.pid)) < 3 and time.monotonic() < deadline:
            time.sleep(0.2)  # two workers and the resource tracker
        workers = _children(proc.pid)
        assert len(workers) >= 3
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    deadline = time.monotonic() + 20
    while any(Path(f"/proc/{w}").exists() for w in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    alive = [w for w in workers if Path(f"/proc/{w}").exists()]
    for w in alive:  # clean up after a failure
        os.kill(w, signal.SIGKILL)
    assert alive == []
