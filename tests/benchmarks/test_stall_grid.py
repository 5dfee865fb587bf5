"""The stall grid's harness: one episode's row, and the summary counted from rows."""

from __future__ import annotations

import json

import pytest

from benchmarks import stall_grid
from ost_env import ost_v0


def test_scenes_include_n_max_equal_to_n_up_to_8():
    assert {(s.get("n_robots"), s.get("n_max")) for s in stall_grid.SCENES.values()} >= {
        (n, n) for n in range(2, 9)
    }


def test_summary_counts_rows_per_scene_and_in_total():
    rows = [
        {
            "scene": "a",
            "seed": 0,
            "completed": True,
            "stalls": 0,
            "stalled_ticks": 0,
            "deadlocks_entered": 1,
            "deadlocks_resolved": 1,
            "deadlocks_unresolved": 0,
        },
        {
            "scene": "a",
            "seed": 1,
            "completed": False,
            "stalls": 2,
            "stalled_ticks": 900,
            "deadlocks_entered": 0,
            "deadlocks_resolved": 0,
            "deadlocks_unresolved": 0,
        },
        {
            "scene": "b",
            "seed": 0,
            "completed": False,
            "stalls": 0,
            "stalled_ticks": 0,
            "deadlocks_entered": 1,
            "deadlocks_resolved": 0,
            "deadlocks_unresolved": 1,
            "ticks_checked": 10_000,
            "violations": {"grip": 3, "free_speed": 1},
            "approach_failures_owner": 1,
            "approach_failures_helper": 2,
        },
    ]
    s = stall_grid.summarise(rows)
    assert s["a"]["episodes"] == 2 and s["a"]["completed"] == 1
    assert s["a"]["stalls"] == 2 and s["a"]["stalled_ticks"] == 900
    assert s["a"]["stalled_seeds"] == [1] and s["a"]["incomplete_seeds"] == [1]
    assert s["b"]["deadlocks_unresolved"] == 1 and s["b"]["incomplete_seeds"] == [0]
    assert s["total"]["episodes"] == 3 and s["total"]["deadlocks_entered"] == 2
    assert s["total"]["stalls"] == 2 and s["total"]["completed"] == 1
    assert s["b"]["violating_seeds"] == [0] and s["a"]["violating_seeds"] == []
    assert s["total"]["violations"]["grip"] == 3 and s["total"]["violations"]["free_speed"] == 1
    assert sum(s["total"]["violations"].values()) == 4 and s["total"]["ticks_checked"] == 10_000
    assert s["b"]["approach_failures_owner"] == 1 and s["total"]["approach_failures_helper"] == 2
    assert s["a"]["approach_failures_owner"] == 0


def test_an_episode_row_and_the_summary_of_progress_lines(tmp_path, capsys):
    row = stall_grid.episode(("N=2 M=8 n_max=2", 0))
    assert row["scene"] == "N=2 M=8 n_max=2" and row["seed"] == 0
    assert row["completed"] and row["stalls"] == 0 and 0 < row["ticks"] < 10_000
    # every tick was checked, from the bodies, and nothing broke an invariant
    assert row["ticks_checked"] == row["ticks"] and row["violations"] == {}
    assert row["approach_failures_owner"] == 0 and row["approach_failures_helper"] == 0
    log = tmp_path / "rows.jsonl"
    log.write_text(json.dumps(row) + "\n", encoding="utf-8")
    assert stall_grid.main(["--summarise", str(log)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["total"]["episodes"] == 1 and summary["total"]["completed"] == 1


def test_bad_arguments_are_rejected():
    with pytest.raises(SystemExit):
        stall_grid.main(["--seeds", "0"])


def test_failed_approaches_are_counted_once_each_by_owner_and_helper():
    env = ost_v0.parallel_env()
    env.reset(seed=0)
    count = stall_grid.ApproachFailures(env)
    while True:  # until a helper is in a WAITING owner's group
        env.step({a: 0 for a in env.agents})
        count.after_step()
        helping = [r for r, a in enumerate(env.robots) if a.state.name == "HELPING"]
        if helping:
            helper = helping[0]
            owner = env.robots[helper].memory.job.owner
            if env.robots[owner].state.name == "WAITING":
                break
        assert env.agents, "no helper in an owner's group before the episode ended"
    assert (count.owners, count.helpers) == (0, 0)  # no approach failed on the way here
    failed = env.motion.approach.failed
    failed[helper] = True  # as after (MAX_REPICKS + 1) * PATIENCE ticks without headway
    count.after_step()
    assert (count.owners, count.helpers) == (0, 1)
    failed[owner] = True
    count.after_step()
    count.after_step()  # still failed: not a new failure
    assert (count.owners, count.helpers) == (1, 1)
