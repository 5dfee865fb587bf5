"""``--approach-failures``: any robot's approach to its job's object may fail, an owner's as a
helper's (the env's approach module fails either: ``ost_env/modules/approach.py``).

The oracle is the env: an owner whose failure is forced there fires the script's rule for it,
and :class:`~ost_env.model_trace.ModelTrace` finds that step among the model's. A model in which
only helpers' approaches fail departs there (it did, before owners were included)."""

from __future__ import annotations

from pathlib import Path

import pytest
from fairness import unfair_classes
from variants import Variant

from ost_env.env import OSTParallelEnv
from ost_env.model_trace import ModelTrace
from ost_env.replay import scene_objects
from protocols import load
from protocols.loader import shipped_dir
from protocols.verify.counterexample import trace
from protocols.verify.explore import explore
from protocols.verify.model import R_JOB, System
from protocols.verify.properties import check
from protocols.verify.run import verify
from protocols.verify.world import Scene

OWNER_RULE = "X30: (WAITING, C-approach-failed, -, IDLE)"


class _HelpersOnly(System):
    """The model as it was: only a helper's approach (to another robot's job) may fail."""

    def _holds(self, key, infos, r, name):  # type: ignore[no-untyped-def]
        job = infos[r].rk[R_JOB]
        if name == "approach-failed" and job is not None and job[1] == r:
            return False
        return super()._holds(key, infos, r, name)


@pytest.fixture
def owner_gives_up(tmp_path: Path) -> Path:
    """hcp whose owner, when its approach fails, gives its job up and stops (IDLE) without a
    word to the helpers it accepted: a bad rule, reachable only through an owner's failure."""
    base = (shipped_dir() / "ost-base.ost").read_text()
    start = base.index("moduleset ost-motion for motion")
    end = base.index("}\n", start)
    motion = base[start:end].replace("moduleset ost-motion", "moduleset owner-motion")
    motion += f"  {OWNER_RULE}\n}}\n"
    owner = Variant(
        "owner-gives-up",
        "hcp whose owner stops when its approach fails",
        ("Test script: hcp whose owner stops (IDLE) when its approach fails.",),
        (
            (
                "protocol owner-gives-up = ost-search, ost-motion, hcp-cooperation",
                motion + "\nprotocol owner-gives-up = ost-search, owner-motion, hcp-cooperation",
            ),
        ),
    )
    text = owner.text((shipped_dir() / "hcp.ost").read_text())
    path = tmp_path / "owner-gives-up.ost"
    path.write_text(text)
    return path


def test_an_owners_approach_may_fail_in_the_model(owner_gives_up: Path) -> None:
    script = load(owner_gives_up)
    scene = Scene(2, (0,), (2,))
    fired = explore(System(script, 2, approach_failures=True), [scene]).fired
    assert ("WAITING", "C-approach-failed", "X30", "IDLE") in fired
    assert ("HELPING", "C-approach-failed", "X13", "RETURNING") in fired  # helpers' still
    # without the option no approach fails
    assert not {f for f in explore(System(script, 2), [scene]).fired if f[2] in ("X13", "X30")}


def test_the_bad_owner_rule_is_found_only_with_approach_failures(owner_gives_up: Path) -> None:
    script = load(owner_gives_up)
    bad = verify(script, robots=2, objects=1, n_max=2, approach_failures=True, scene=[(0, 2)])
    assert [f.prop for f in bad.findings][:2] == ["deadlock", "completion"]
    # the deadlock's shortest trace: the owner accepts its helper, its approach fails, it stops
    assert "| WAITING | C-approach-failed (C-approach-failed) | - | IDLE |" in bad.reports[0]
    assert verify(script, robots=2, objects=1, n_max=2, scene=[(0, 2)]).ok
    # hcp has no rule for an owner's failure (the owner keeps approaching): including owners
    # changes none of its states
    hcp = load("hcp")
    for scene in (Scene(2, (0,), (2,)), Scene(2, (0, 1), (1, 2))):
        now = explore(System(hcp, 2, approach_failures=True), [scene])
        before = explore(_HelpersOnly(hcp, 2, approach_failures=True), [scene])
        assert len(now.keys) == len(before.keys) and now.fired == before.fired
        assert all(now.keys[i] == before.keys[i] for i in range(len(now.keys)))


@pytest.mark.parametrize("owners", [True, False])
def test_an_owners_failure_in_the_env_is_a_step_of_the_model(
    owner_gives_up: Path, owners: bool
) -> None:
    env = OSTParallelEnv(
        script=str(owner_gives_up),
        n_robots=2,
        objects=scene_objects(2, [0], [2]),
        max_cycles=300,
        record_trace=True,
    )
    env.reset(seed=0)
    model = (System if owners else _HelpersOnly)(env.script, 2, approach_failures=True)
    watch = ModelTrace(env, system=model)
    forced = None
    while env.agents:
        owner = env.robots[0]
        if forced is None and owner.state.name == "WAITING" and owner.memory.partners:
            env.motion.approach.failed[0] = True  # what MAX_REPICKS changes without arrival set
            forced = env.tick
        env.step({a: 0 for a in env.agents})
    result = watch.finish()
    assert forced is not None
    fired = [(f.tick, f.robot, f.rule) for f in env.manager.engine.firings if f.rule == "X30"]
    assert fired == [(forced + 1, 0, "X30")] and env.robots[0].state.name == "IDLE"
    assert result.checked.get("C-approach-failed") == 1
    if owners:
        assert result.count == 0, "\n".join(d.describe() for d in result.departures)
    else:  # the narrower model has no such step
        first = result.departures[0]
        assert (first.tick, first.robot, first.what) == (forced + 1, 0, "C-approach-failed")


def test_a_progress_cycle_is_printed_as_a_fair_one() -> None:
    # hcp with approach failures, N = 2, one n = 2 object: the fair cycle is the helper's
    # approach failing each time it comes (X14: it withdraws, is asked again, accepts). The
    # shortest cycle through its entry (the owner timing out while the helper, HELPING,
    # answers notblocked and never arrives) is not fair: the helper's arrival is enabled
    # throughout and never taken, and such a cycle was what the table used to show.
    system = System(load("hcp"), 2, approach_failures=True)
    graph = explore(system, [Scene(2, (0,), (2,))])
    findings = check(graph, system.behaviour)
    assert [f.prop for f in findings] == ["progress"]
    assert unfair_classes(system, graph, findings[0]) == set()
    _, steps, cycle_from = trace(system, graph, findings[0])
    rules = {f.rule for s in steps[cycle_from:] for f in s.transition.firings}
    assert {"X14", "X15"} <= rules  # withdraws; its owner asks for help again
