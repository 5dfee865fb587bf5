"""Where the episodes run: in this process, in worker processes, or on a Ray cluster.

Every backend calls the same :func:`baselines.runner.run_task` on the same picklable
:class:`~baselines.runner.Task`, so the outcomes are the same; only the parent process sees the
results (it stores them), so a cluster's workers need no shared disk. At most ``2 x workers``
tasks are in flight, so that a sweep that is killed loses at most those.

A worker process that dies (a crash in native code, the OOM killer) breaks a whole process
pool, and every task in flight fails with it. Those tasks are then run again one at a time,
each in a pool of its own: a task that breaks that pool too is recorded as an error, the
others get their real outcome.
"""

from __future__ import annotations

import multiprocessing
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from baselines.runner import Task, run_task

BACKENDS = ("serial", "processes", "ray")

Keep = Callable[[Task, dict[str, Any]], None]


def run_all(
    tasks: Sequence[Task], keep: Keep, *, workers: int, backend: str, address: str | None
) -> None:
    """Run every task, handing each outcome to ``keep`` as it arrives."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an int >= 1, got {workers!r}")
    if address is not None and backend != "ray":
        raise ValueError(f"address is for the ray backend only, got backend {backend!r}")
    if backend == "serial" or not tasks:
        for task in tasks:
            keep(task, run_task(task))
    elif backend == "processes":
        _processes(tasks, keep, workers)
    else:
        _ray(tasks, keep, workers, address)


def crashed(task: Task, why: str) -> dict[str, Any]:
    return {
        "status": "error",
        "config": None,
        "metrics": None,
        "error": f"worker died: {why}",
        "traceback": None,
    }


def _pool(workers: int) -> ProcessPoolExecutor:
    # spawn: a fresh interpreter per worker (no forked threads or half-held locks)
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))


def _processes(tasks: Sequence[Task], keep: Keep, workers: int) -> None:
    todo = deque(tasks)
    order = {id(t): i for i, t in enumerate(tasks)}
    broken: list[Task] = []
    pool = _pool(workers)
    try:
        running: dict[Future[dict[str, Any]], Task] = {}
        while todo or running:
            while todo and len(running) < 2 * workers:
                task = todo.popleft()
                running[pool.submit(run_task, task)] = task
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in sorted(done, key=lambda f: order[id(running[f])]):
                task = running.pop(future)
                try:
                    keep(task, future.result())
                except BrokenProcessPool:
                    broken.append(task)
            if broken:  # every task still running failed with the pool
                broken.extend(running.values())
                running.clear()
                pool.shutdown(wait=True, cancel_futures=True)
                for task in broken:
                    keep(task, _alone(task))
                broken.clear()
                pool = _pool(workers)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _alone(task: Task) -> dict[str, Any]:
    """Run ``task`` in a pool of its own: its real outcome, or an error if it kills the pool."""
    with _pool(1) as pool:
        try:
            return pool.submit(run_task, task).result()
        except BrokenProcessPool as exc:
            return crashed(task, str(exc) or "the worker process exited")


def _ray(tasks: Sequence[Task], keep: Keep, workers: int, address: str | None) -> None:
    try:
        import ray
    except ImportError:
        raise ValueError(
            'backend "ray" needs Ray: pip install "ost-env[cluster]" (ray>=2.9)'
        ) from None
    started = not ray.is_initialized()
    if started:
        if address is None:
            # a local cluster; its workers import this checkout, as the processes do
            root = str(Path(__file__).resolve().parents[1])
            ray.init(
                num_cpus=workers,
                include_dashboard=False,
                log_to_driver=False,
                runtime_env={"env_vars": {"PYTHONPATH": root}},
            )
        else:
            ray.init(address=address, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(run_task)
        todo = deque(tasks)
        running: dict[Any, Task] = {}
        limit = 2 * max(workers, int(ray.cluster_resources().get("CPU", workers)))
        while todo or running:
            while todo and len(running) < limit:
                task = todo.popleft()
                running[remote.remote(task)] = task
            done, _ = ray.wait(list(running), num_returns=1)
            for ref in done:
                task = running.pop(ref)
                try:
                    outcome = ray.get(ref)
                except Exception as exc:  # a worker that died: that episode is an error
                    outcome = crashed(task, f"{type(exc).__name__}: {exc}")
                keep(task, outcome)
    finally:
        if started:
            ray.shutdown()
