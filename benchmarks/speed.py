"""Speed of the OST environment, every module scripted, against its floor and its peers.

``python -m benchmarks.speed`` prints, from interleaved repeats (best of each):

- env steps/s and robot-steps/s for N robots (M = 2N objects, area growing with N so the density
  of the default 4-robot scene is kept; N = 4 is the default scenario itself);
- the floor: the bare pymunk space holding the same bodies, stepped with the same substeps, plus
  a null PettingZoo step that only builds the five result dicts and N observation arrays;
- the cost split of a step by phase (protocol modules, navigation, physics, observation, rest);
- reset cost in steps, memory per instance, whole episodes per second with one process per core;
- the first episode in a fresh process against a warm one, with the compiled kernels loaded
  from numba's on-disk cache and compiled afresh;
- with ``--peers``, the peer environments that are installed (lbforaging, rware, mpe2), in the
  same run; with ``--profile``, the costliest functions at N = 8 (cProfile).

Figures move 30-40 % with machine load: compare rows of one run only. ``--quick`` runs a tiny
version (for CI: it checks the harness, not the machine).
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
import pymunk

from benchmarks.peers import PEERS, peer_steps_per_second
from ost_env import ost_v0


def scenario(n_robots: int) -> dict[str, Any]:
    """The default scenario at N = 4; otherwise M = 2N with the area scaled to keep density."""
    if n_robots == 4:
        return {}
    side = 20.0 * math.sqrt(n_robots / 4)
    return {
        "n_robots": n_robots,
        "n_objects": 2 * n_robots,
        "area_width": side,
        "area_height": side,
    }


def steps_per_second(config: dict[str, Any], steps: int, seed: int = 0) -> float:
    """No-op steps per second, timed after ``steps // 2`` untimed steps (robots leave their
    home points, messages start to flow), resetting whenever an episode ends."""
    env = ost_v0.parallel_env(**config)
    env.reset(seed=seed)
    seed = play(env, steps // 2, seed)
    start = time.perf_counter()
    play(env, steps, seed)
    return steps / (time.perf_counter() - start)


def play(env: Any, steps: int, seed: int) -> int:
    """``steps`` no-op steps of a reset ``env``, resetting with the next seed whenever an
    episode ends; returns the seed of the episode in progress."""
    noop = {a: 0 for a in env.possible_agents}
    for _ in range(steps):
        if not env.agents:
            seed += 1
            env.reset(seed=seed)
        env.step(noop)
    return seed


def cost_split(config: dict[str, Any], steps: int) -> dict[str, float]:
    """Microseconds per step in each phase (the env's public ``time_phases`` hook), the rest of
    ``step`` (validation, observations and infos), and the whole timed step (their sum), over
    the same steps as :func:`steps_per_second` (half as many untimed first)."""
    env = ost_v0.parallel_env(**config)
    env.reset(seed=0)
    seed = play(env, steps // 2, 0)
    env.time_phases = True
    start = time.perf_counter()
    play(env, steps, seed)
    total = time.perf_counter() - start
    out = {k: v / steps * 1e6 for k, v in env.phase_seconds.items()}
    out["rest"] = total / steps * 1e6 - sum(out.values())
    out["step"] = total / steps * 1e6
    return out


def checked_split(
    config: dict[str, Any], steps: int, repeats: int
) -> tuple[dict[str, float], float]:
    """The cost split of the fastest of ``repeats`` timed runs, and the untimed step (us) of
    the fastest of as many untimed runs interleaved with them: the phases add up to the timed
    step by construction; the ratio timed / untimed says what the timing itself costs."""
    splits, untimed = [], []
    for _ in range(repeats):
        splits.append(cost_split(config, steps))
        untimed.append(1e6 / steps_per_second(config, steps))
    return min(splits, key=lambda split: split["step"]), min(untimed)


def learning_rates(config: dict[str, Any], episodes: int) -> tuple[float, float, float]:
    """A learned cooperation module answered with the script's choices in decision mode:
    decision steps/s, ticks/s, and decisions per episode."""
    env = ost_v0.parallel_env(**config, learned_modules=("cooperation",), step_mode="decision")
    steps = ticks = 0
    start = time.perf_counter()
    for seed in range(episodes):
        env.reset(seed=seed)
        while env.agents:
            actions = {a: env.scripted_action(a) for a in env.agents}
            _, _, _, _, infos = env.step(actions)
            steps += 1
            ticks += infos["robot_0"]["ticks"]
    seconds = time.perf_counter() - start
    return steps / seconds, ticks / seconds, steps / episodes


def bare_pymunk_steps_per_second(config: dict[str, Any], steps: int) -> float:
    """The same robots and objects in a bare space with walls, stepped with the same substeps."""
    env = ost_v0.parallel_env(**config)
    env.reset(seed=0)
    world = env.world
    p = world.params
    space = pymunk.Space()
    w, h = p.area_width, p.area_height
    for a, b in (((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))):
        space.add(pymunk.Segment(space.static_body, a, b, 0.1))
    bodies = []
    for x, y in world.robot_positions.tolist():
        body = pymunk.Body(1.0, math.inf)
        body.position = (x, y)
        space.add(body, pymunk.Circle(body, p.robot_radius))
        bodies.append(body)
    for (x, y), r in zip(world.object_positions.tolist(), world.object_radii.tolist(), strict=True):
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = (x, y)
        space.add(body, pymunk.Circle(body, r))
    rng = np.random.default_rng(0)
    velocities = [tuple(v) for v in rng.uniform(-0.5, 0.5, (len(bodies), 2)).tolist()]
    sub = p.dt / p.substeps
    start = time.perf_counter()
    for _ in range(steps):
        for body, v in zip(bodies, velocities, strict=True):
            body.velocity = v
        for _ in range(p.substeps):
            space.step(sub)
    return steps / (time.perf_counter() - start)


def null_step_per_second(n_robots: int, obs_size: int, steps: int) -> float:
    """A step that only builds the five result dicts and the observation arrays."""
    agents = [f"robot_{i}" for i in range(n_robots)]
    start = time.perf_counter()
    for _ in range(steps):
        rows = np.zeros((n_robots, obs_size), dtype=np.float32)
        obs = {a: rows[i].copy() for i, a in enumerate(agents)}
        rewards = {a: 0.0 for a in agents}
        terms = {a: False for a in agents}
        truncs = {a: False for a in agents}
        infos: dict[str, dict[str, Any]] = {a: {} for a in agents}
        del obs, rewards, terms, truncs, infos
    return steps / (time.perf_counter() - start)


def reset_cost_in_steps(config: dict[str, Any], repeats: int = 20) -> float:
    env = ost_v0.parallel_env(**config)
    env.reset(seed=0)
    start = time.perf_counter()
    for seed in range(repeats):
        env.reset(seed=seed)
    reset_s = (time.perf_counter() - start) / repeats
    return reset_s * steps_per_second(config, 300)


def megabytes_per_instance(config: dict[str, Any], count: int) -> tuple[float, float]:
    """(Python heap, resident set growth) per instance, in MB, for ``count`` reset instances.

    tracemalloc sees only Python allocations; the growth of the peak resident set also counts
    pymunk's C memory (measured once, in a fresh process, so the growth is this job's own)."""
    gc.collect()
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    tracemalloc.start()
    envs = []
    for seed in range(count):
        env = ost_v0.parallel_env(**config)
        env.reset(seed=seed)
        envs.append(env)
    current, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss_after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    del envs
    return current / count / 2**20, (rss_after - rss_before) / 1024 / count


def _memory_job(count: int) -> tuple[float, float]:
    return megabytes_per_instance({}, count)


def _episode(seed: int) -> int:
    env = ost_v0.parallel_env()
    env.reset(seed=seed)
    noop = {a: 0 for a in env.possible_agents}
    while env.agents:
        env.step(noop)
    return env.tick


_FIRST_EPISODE = """
import json, time
start = time.perf_counter()
from ost_env import ost_v0
imported = time.perf_counter()
def episode():
    env = ost_v0.parallel_env()
    env.reset(seed=0)
    noop = {a: 0 for a in env.possible_agents}
    while env.agents:
        env.step(noop)
    return env.tick
t0 = time.perf_counter(); ticks = episode(); t1 = time.perf_counter(); episode()
t2 = time.perf_counter()
print(json.dumps([imported - start, t1 - t0, t2 - t1, ticks]))
"""


def profile_table(config: dict[str, Any], steps: int, top: int = 15) -> str:
    """The functions that cost most (own time, cProfile) over ``steps`` no-op steps, as a
    Markdown table in microseconds per step. cProfile slows Python calls several times more than
    C calls (numpy, pymunk, the compiled kernels), so read the ranking, not the sums."""
    import cProfile
    import pstats

    env = ost_v0.parallel_env(**config)
    env.reset(seed=0)
    seed = play(env, steps // 2, 0)
    profiler = cProfile.Profile()
    profiler.enable()
    play(env, steps, seed)
    profiler.disable()
    stats = pstats.Stats(profiler).stats  # type: ignore[attr-defined]
    rows = sorted(stats.items(), key=lambda kv: -kv[1][2])[:top]
    lines = [
        "| function | calls per step | own us/step | with callees us/step |",
        "|---|---|---|---|",
    ]
    for (file, line, name), (_, calls, own, cum, _) in rows:
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        where = os.path.relpath(file, root) if file.startswith(root) else file
        where = where.split("site-packages/")[-1] if file != "~" else ""
        label = f"{where}:{line} {name}" if where else name
        lines.append(
            f"| `{label}` | {calls / steps:.1f} | {own / steps * 1e6:.1f} | "
            f"{cum / steps * 1e6:.1f} |"
        )
    return "\n".join(lines)


def first_episode(cold: bool) -> tuple[float, float, float, int]:
    """In a fresh Python process: seconds to import ``ost_env``, to play the default episode
    (seed 0) first, to play it again (warm), and its ticks. The first includes loading the
    compiled kernels from numba's on-disk cache, or with ``cold`` compiling them (an empty
    cache directory)."""
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        if cold:
            env["NUMBA_CACHE_DIR"] = cache
        out = subprocess.run(
            [sys.executable, "-c", _FIRST_EPISODE], env=env, capture_output=True, text=True
        )
    if out.returncode:
        raise RuntimeError(f"the first-episode process failed:\n{out.stderr}")
    imported, first, warm, ticks = json.loads(out.stdout.strip().splitlines()[-1])
    return imported, first, warm, int(ticks)


def episodes_per_second(episodes: int, workers: int) -> float:
    start = time.perf_counter()
    with ProcessPoolExecutor(workers) as pool:
        list(pool.map(_episode, range(episodes)))
    return episodes / (time.perf_counter() - start)


def best_of(repeats: int, jobs: dict[str, Callable[[], float]]) -> dict[str, float]:
    """Run every job once per round, interleaved, and keep each job's best."""
    best = dict.fromkeys(jobs, 0.0)
    for _ in range(repeats):
        for key, job in jobs.items():
            best[key] = max(best[key], job())
    return best


def plot_scaling(path: str, robots: Sequence[int], best: dict[str, float]) -> None:
    """Microseconds per robot-step against N, for the env and for its floor."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ost_env.atomic import write_bytes

    env = [1e6 / (best[f"env {n}"] * n) for n in robots]
    floor = [1e6 / n * (1 / best[f"bare {n}"] + 1 / best[f"null {n}"]) for n in robots]
    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=100)
    ax.plot(robots, env, "o-", label="ost_v0, every module scripted")
    ax.plot(robots, floor, "s--", label="floor: bare pymunk + null step")
    ax.set_xscale("log", base=2)
    ax.set_xticks(list(robots), [str(n) for n in robots])
    ax.set_xlabel("robots N (M = 2N objects, area grows with N)")
    ax.set_ylabel("us per robot-step")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    write_bytes(path, buffer.getvalue())


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.speed",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--robots",
        type=int,
        nargs="+",
        default=[4, 8, 16, 32, 64, 128, 256],
        help="team sizes N of the table (M = 2N objects)",
    )
    parser.add_argument("--steps", type=int, default=1000, help="timed steps per run at N <= 8")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved runs; best kept")
    parser.add_argument("--peers", action="store_true", help="also run installed peers")
    parser.add_argument("--episodes", type=int, default=8, help="episodes for the sweep figure")
    parser.add_argument("--quick", action="store_true", help="a tiny run that checks the harness")
    parser.add_argument("--plot", help="write the scaling plot (PNG) here (needs matplotlib)")
    parser.add_argument(
        "--profile", action="store_true", help="also print the costliest functions at N = 8"
    )
    args = parser.parse_args(argv)
    if args.quick:
        args.robots, args.steps, args.repeats, args.episodes = [4, 8], 50, 1, 2
    print(
        f"# {time.strftime('%Y-%m-%d %H:%M')}, {platform.processor() or platform.machine()}, "
        f"python {platform.python_version()}, numpy {np.__version__}, pymunk {pymunk.version}"
    )
    jobs: dict[str, Callable[[], float]] = {}
    for n in args.robots:
        steps = max(args.steps * 8 // max(n, 8), 100)
        jobs[f"env {n}"] = lambda n=n, s=steps: steps_per_second(scenario(n), s)
        jobs[f"bare {n}"] = lambda n=n, s=steps: bare_pymunk_steps_per_second(scenario(n), s)
        jobs[f"null {n}"] = lambda n=n, s=steps: null_step_per_second(n, 40, s * 10)
    peers: dict[str, float | None] = {}
    if args.peers:
        for name in PEERS:
            peers[name] = peer_steps_per_second(name, args.steps)  # None: not installed
            if peers[name] is not None:
                jobs[f"peer {name}"] = lambda name=name: (
                    peer_steps_per_second(name, args.steps) or 0.0
                )
    best = best_of(args.repeats, jobs)
    print(
        "\n| N | env steps/s | robot-steps/s | us/robot-step | floor steps/s (pymunk + null) "
        "| env / floor |"
    )
    print("|---|---|---|---|---|---|")
    for n in args.robots:
        env = best[f"env {n}"]
        floor = 1.0 / (1.0 / best[f"bare {n}"] + 1.0 / best[f"null {n}"])
        print(
            f"| {n} | {env:,.0f} | {env * n:,.0f} | {1e6 / (env * n):.1f} | {floor:,.0f} "
            f"| {floor / env:.1f}x |"
        )
    if args.plot:
        plot_scaling(args.plot, args.robots, best)
        print(f"\nwrote {args.plot}")
    if args.peers:
        print("\n| peer (8 agents unless named) | env steps/s |\n|---|---|")
        for name in PEERS:
            value = best.get(f"peer {name}") if peers[name] is not None else None
            print(f"| {name} | {'not installed' if value is None else f'{value:,.0f}'} |")
    print(
        "\n| learned cooperation, decision mode | decision steps/s | ticks/s | "
        "decisions per episode | all-scripted ticks/s (same run) |\n|---|---|---|---|---|"
    )
    for n in (4, 8):
        episodes = 1 if args.quick else 6
        decisions, ticks, per_episode = learning_rates(scenario(n), episodes)
        scripted = steps_per_second(scenario(n), max(args.steps, 100))
        print(
            f"| N = {n} | {decisions:,.0f} | {ticks:,.0f} | {per_episode:.0f} | {scripted:,.0f} |"
        )
    split_n = 8 if 8 in args.robots else args.robots[0]
    split, untimed = checked_split(scenario(split_n), args.steps, args.repeats)
    step = split.pop("step")
    print(
        f"\nCost split at N = {split_n}, us per step: "
        + ", ".join(f"{k} {v:.0f}" for k, v in split.items())
        + f"; sum {step:.0f} us, the same steps untimed {untimed:.0f} us "
        f"(phases / untimed step = {step / untimed:.2f})"
    )
    if args.profile:
        print(f"\nCostliest functions at N = {split_n} (cProfile, own time):\n")
        print(profile_table(scenario(split_n), args.steps))
        print()
    print(f"reset of the default scenario costs {reset_cost_in_steps({}):.1f} steps")
    first_episode(cold=False)  # fills the on-disk cache if this checkout has none yet
    for cold in (False,) if args.quick else (False, True):  # compiling takes ~30 s
        imported, first, warm, ticks = first_episode(cold)
        how = "compiling the kernels" if cold else "kernels from the cache"
        print(
            f"first episode in a fresh process ({how}): "
            f"{first:.2f} s against {warm:.2f} s warm ({first / warm:.2f}x; default scenario, "
            f"seed 0, {ticks:,} ticks); import ost_env {imported:.2f} s"
        )
    count = 8 if args.quick else 64
    with ProcessPoolExecutor(1) as pool:
        heap, rss = pool.submit(_memory_job, count).result()
    print(
        f"memory: {heap:.2f} MB Python heap and {rss:.2f} MB resident per instance "
        f"({count} default instances in one fresh process)"
    )
    workers = 2
    print(
        f"sweep: {episodes_per_second(args.episodes, workers):.2f} default episodes/s "
        f"with {workers} processes"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
