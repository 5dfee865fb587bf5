"""Stress grid for issue 8: scripted episodes (all actions 0, script hcp) over scenes that
include n_max = N up to 8, counted by the stall detector and the deadlock oracle, with the
world's invariants (:mod:`ost_env.invariants`) checked on every tick from the pymunk bodies,
and the approaches that failed (the motion module's ``C-approach-failed``), by owners and helpers.

Run: ``python -m benchmarks.stall_grid [--seeds K] [--processes P] [--out FILE]``. Each scene
runs seeds 0..K-1 (seed-major). Every episode's row goes to stderr as it ends (JSON lines;
``--summarise FILE`` turns them into the summary of a run cut short). The summary (episodes,
completed, stalls, stalled ticks, deadlocks entered / resolved / unresolved, invariant
violations by kind (ticks over tolerance), ticks checked and failed approaches, the seeds that
stalled, did not complete or broke an invariant) is printed as JSON and, with ``--out``,
written atomically. An episode that did not complete without a stall was still progressing at
``max_cycles``: its ``longest_no_progress_ticks`` says how far it was from one.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable
from multiprocessing import Pool
from typing import Any

import numpy as np

from ost_env import ost_v0
from ost_env.atomic import write_with
from ost_env.env import OSTParallelEnv
from ost_env.invariants import KINDS, watch

SCENES: dict[str, dict[str, Any]] = {
    "default N=4 M=8 n_max=3": {},
    **{f"N={n} M=8 n_max={n}": {"n_robots": n, "n_max": n} for n in range(2, 9)},
}
"""Name -> config overrides of each scene of the grid."""


class ApproachFailures:
    """Counts the approaches that fail (``C-approach-failed`` starts to hold for a robot), read
    from the motion module after every step: by owners (the robot's job is its own find; hcp
    has no rule for it in WAITING) and by helpers (X13, X14: it withdraws)."""

    def __init__(self, env: OSTParallelEnv) -> None:
        self.env = env
        self.owners = 0
        self.helpers = 0
        self._before = np.zeros(len(env.robots), dtype=bool)

    def after_step(self) -> None:
        failed = self.env.motion.approach.failed
        for robot in np.flatnonzero(failed & ~self._before):
            job = self.env.robots[int(robot)].memory.job
            if job is not None and job.owner == int(robot):
                self.owners += 1
            else:
                self.helpers += 1
        self._before = failed.copy()


def episode(job: tuple[str, int]) -> dict[str, Any]:
    """One scripted episode of scene ``job[0]`` with seed ``job[1]``, every tick checked: its
    record's counts, the invariant violations (ticks over tolerance) by kind and the failed
    approaches."""
    name, seed = job
    env = ost_v0.parallel_env(**SCENES[name])
    env.reset(seed=seed)
    check = watch(env.world)
    approaches = ApproachFailures(env)
    while env.agents:
        env.step({a: 0 for a in env.agents})
        approaches.after_step()
    record = env.episode_record()
    keys = (
        "completed",
        "ticks",
        "delivered",
        "stalls",
        "stalled_ticks",
        "longest_no_progress_ticks",
        "deadlocks_entered",
        "deadlocks_resolved",
        "deadlocks_unresolved",
    )
    row = {"scene": name, "seed": seed, **{k: record[k] for k in keys}}
    row["ticks_checked"] = check.tick
    row["violations"] = {k: c for k, c in check.counts().items() if c}
    row["approach_failures_owner"] = approaches.owners
    row["approach_failures_helper"] = approaches.helpers
    return row


def summarise(rows: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """Per scene and in total: episodes, completed, stalls, stalled ticks, deadlocks, ticks
    checked, invariant violations by kind (ticks over tolerance) and failed approaches (owners,
    helpers), and per scene the seeds that stalled, did not complete or broke an invariant."""
    out: dict[str, dict[str, Any]] = {}
    sums = ("stalls", "stalled_ticks", "deadlocks_entered", "deadlocks_resolved")
    failures = ("approach_failures_owner", "approach_failures_helper")
    for row in rows:
        for key in (row["scene"], "total"):
            s = out.setdefault(
                key,
                {
                    "episodes": 0,
                    "completed": 0,
                    **dict.fromkeys(sums, 0),
                    "deadlocks_unresolved": 0,
                    "ticks_checked": 0,
                    **dict.fromkeys(failures, 0),
                    "violations": dict.fromkeys(KINDS, 0),
                    "stalled_seeds": [],
                    "incomplete_seeds": [],
                    "violating_seeds": [],
                },
            )
            s["episodes"] += 1
            s["completed"] += int(row["completed"])
            for k in sums:
                s[k] += row[k]
            s["deadlocks_unresolved"] += row["deadlocks_unresolved"]
            s["ticks_checked"] += row.get("ticks_checked", 0)
            for k in failures:
                s[k] += row.get(k, 0)
            for kind, count in row.get("violations", {}).items():
                s["violations"][kind] += count
            if key != "total":
                if row["stalls"]:
                    s["stalled_seeds"].append(row["seed"])
                if not row["completed"]:
                    s["incomplete_seeds"].append(row["seed"])
                if row.get("violations"):
                    s["violating_seeds"].append(row["seed"])
    for s in out.values():
        for k in ("stalled_seeds", "incomplete_seeds", "violating_seeds"):
            s[k].sort()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=125, help="seeds per scene (8 scenes)")
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--out", default=None, help="write the summary JSON here")
    parser.add_argument(
        "--summarise", default=None, help="summarise the progress lines of an earlier run instead"
    )
    args = parser.parse_args(argv)
    if args.summarise:
        with open(args.summarise, encoding="utf-8") as f:
            rows = [json.loads(line) for line in f if line.startswith("{")]
        print(json.dumps(summarise(rows), indent=1))
        return 0
    if args.seeds < 1 or args.processes < 1:
        parser.error("--seeds and --processes must be >= 1")
    # Seed-major, so that a run cut short has covered every scene alike.
    jobs = [(name, seed) for seed in range(args.seeds) for name in SCENES]
    rows = []
    with Pool(args.processes) as pool:
        for row in pool.imap_unordered(episode, jobs):
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)  # progress, one line an episode
    summary = summarise(rows)
    text = json.dumps(summary, indent=1)
    print(text)
    if args.out:
        write_with(args.out, lambda f: f.write(text.encode()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
