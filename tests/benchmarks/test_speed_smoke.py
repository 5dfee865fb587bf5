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
    split = re.search(
        r"Cost split at N = 8, us per step: modules \d+, navigation \d+, physics \d+, "
        r"observation \d+, rest -?\d+; sum (\d+) us, the same steps untimed (\d+) us "
        r"\(phases / untimed step = ([\d.]+)\)",
        out,
    )
    assert split, out
    assert re.search(r"reset of the default scenario costs [\d.]+ steps", out)
    assert re.search(r"memory: [\d.]+ MB Python heap and [\d.]+ MB resident", out)
    assert re.search(r"sweep: [\d.]+ default episodes/s", out)
    first = re.search(
        r"first episode in a fresh process \(kernels from the cache\): ([\d.]+) s against "
        r"([\d.]+) s warm \(([\d.]+)x; default scenario, seed 0, ([\d,]+) ticks\)",
        out,
    )
    assert first, out
    assert float(first[1]) > 0 and float(first[2]) > 0 and int(first[4].replace(",", "")) > 100
    assert re.search(r"^\| N = 4 \| [\d,]+ \| [\d,]+ \| \d+ \| [\d,]+ \|$", out, re.M)


def test_phase_timing_does_not_change_the_env_and_adds_up():
    """The public timing hook must not change what the env does, and its phases must account
    for most of a step."""
    import time

    plain = speed.ost_v0.parallel_env()
    timed = speed.ost_v0.parallel_env()
    timed.time_phases = True
    for env in (plain, timed):
        env.reset(seed=3)
    start = time.perf_counter()
    for _ in range(200):
        timed.step({a: 0 for a in timed.agents})
    total = time.perf_counter() - start
    for _ in range(200):
        plain.step({a: 0 for a in plain.agents})
    assert (plain.world.robot_positions == timed.world.robot_positions).all()
    assert all(v > 0 for v in timed.phase_seconds.values())
    assert sum(timed.phase_seconds.values()) < total


def test_cost_split_adds_up_to_the_measured_step():
    """The phases and the rest are the timed step; against the same steps untimed the ratio is
    near 1 (the benchmark prints it; a generous bound here, as timings move with load)."""
    split, untimed = speed.checked_split({}, 200, 2)
    step = split.pop("step")
    assert split["rest"] >= 0  # the phases never exceed the step they are part of
    assert abs(sum(split.values()) - step) < 1e-6 * step
    ratio = step / untimed
    print(f"phases {step:.0f} us per step, untimed step {untimed:.0f} us, ratio {ratio:.2f}")
    assert 0.5 < ratio < 2.0


def test_learning_rates_count_decisions_and_ticks():
    rates = speed.learning_rates({}, 1)
    assert rates[0] > 0 and rates[1] > rates[0] and rates[2] >= 1
