"""The speed benchmark's harness runs and prints every figure (no threshold: speed targets live
in the benchmark's output, not in tests)."""

from __future__ import annotations

import re

from benchmarks import speed


def test_quick_benchmark_prints_every_figure(capsys):
    assert speed.main(["--quick"]) == 0
    out = capsys.readouterr().out
    rows = re.findall(r"^\| (\d+) \| ([\d,]+) \| ([\d,]+) \|", out, re.M)
    assert [int(n) for n, _, _ in rows] == [4, 8]
    for n, env, robot in rows:
        env_rate = int(env.replace(",", ""))
        assert env_rate > 0 and abs(int(robot.replace(",", "")) - env_rate * int(n)) <= int(n)
    assert re.search(r"Cost split at N = 8, us per step: modules \d+, navigation \d+", out)
    assert re.search(r"reset of the default scenario costs [\d.]+ steps", out)
    assert re.search(r"memory: [\d.]+ MB Python heap and [\d.]+ MB resident", out)
    assert re.search(r"sweep: [\d.]+ default episodes/s", out)


def test_timed_env_matches_the_plain_env():
    """The stopwatch subclass must not change what the env does."""
    plain = speed.ost_v0.parallel_env()
    timed = speed.TimedEnv()
    for env in (plain, timed):
        env.reset(seed=3)
        for _ in range(200):
            env.step({a: 0 for a in env.agents})
    assert (plain.world.robot_positions == timed.world.robot_positions).all()
    assert all(v > 0 for v in timed.spent.values())
