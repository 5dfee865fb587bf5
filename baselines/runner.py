"""The evaluation runner: the same (scene, seed) episodes for every controller, one record each.

This is the one runner behind ``ost-bench`` and training's evaluation::

    from baselines.controllers import parse_controller
    from baselines.runner import Scene, evaluate

    records = evaluate(
        [parse_controller("hcp"), parse_controller("random")],
        [Scene("n3-m12", {"n_robots": 3, "n_objects": 12, "n_max": 3})],
        seeds=range(10),
    )

Each episode is played in tick mode (one tick per step), so that :class:`Monitor` sees every
tick: when the oracle's deadlocks begin and end, and which ``blocked`` broadcasts of the protocol
were sent while the oracle's verdict did not hold. The policy of a controller with learned
modules is asked only on steps where a decision is pending; a learned decision sees the same
observation in tick mode as in decision mode, since both pause at the same place. Nothing
random is drawn outside the env's own generator and the controller's seeded one, so a record
depends only on (scene, controller, seed) and the package versions.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from baselines.controllers import Controller
from baselines.episode_metrics import Monitor, status_of
from ost_env import ost_v0
from ost_env.config import OSTConfig

CONTROLLER_KEYS = ("script", "learned_modules", "step_mode", "decision_options")
"""Env settings that belong to the controller, never to a scene."""


@dataclass(frozen=True)
class Scene:
    """A named env configuration (every OSTConfig field but the controller's)."""

    name: str
    config: Mapping[str, Any] = field(default_factory=dict)
    family: str = ""
    """Scenes of one family differ in one swept setting (a report groups them)."""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or "/" in self.name:
            raise ValueError(
                f"scene name must be a non-empty string without '/', got {self.name!r}"
            )
        taken = sorted(set(self.config) & set(CONTROLLER_KEYS))
        if taken:
            raise ValueError(
                f"scene {self.name!r} sets {taken}: these belong to the controller "
                f"(script, learned modules, step mode, decision options)"
            )
        OSTConfig.from_dict(self.config)  # a bad setting fails now, naming the field


@dataclass(frozen=True)
class Task:
    """One episode to play."""

    scene: Scene
    controller: Controller
    seed: int

    @property
    def key(self) -> tuple[str, str, int]:
        return (self.scene.name, self.controller.name, self.seed)


def tasks_for(
    controllers: Sequence[Controller], scenes: Sequence[Scene], seeds: Iterable[int]
) -> list[Task]:
    """Every (scene, controller, seed), scene-major then seed then controller: the controllers
    of one (scene, seed) run next to each other, so a partial sweep compares like with like."""
    seed_list = [int(s) for s in seeds]
    if any(s < 0 for s in seed_list):
        raise ValueError(f"seeds must be ints >= 0, got {seed_list}")
    names = [s.name for s in scenes]
    if len(set(names)) != len(names):
        raise ValueError(f"scene names must be distinct, got {names}")
    return [Task(sc, c, s) for sc in scenes for s in seed_list for c in controllers]


def episode_config(task: Task) -> dict[str, Any]:
    """The full env configuration of a task (scene settings plus the controller's)."""
    config = dict(task.scene.config)
    config.update(task.controller.env_overrides(task.scene.config))
    return OSTConfig.from_dict(config).to_dict()


def run_task(task: Task) -> dict[str, Any]:
    """Play one episode; return its outcome (never raises for the episode's own failure: an
    exception becomes status ``error`` with the traceback, so a sweep goes on)."""
    try:
        config = episode_config(task)
        return {
            "status": None,
            "config": config,
            **_play(task, config),
        }
    except Exception as exc:  # the episode's failure is data: recorded, not fatal to the sweep
        return {
            "status": "error",
            "config": None,
            "metrics": None,
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(limit=8),
        }


def _play(task: Task, config: dict[str, Any]) -> dict[str, Any]:
    config = dict(config)
    config.pop("render_mode", None)
    env = ost_v0.parallel_env(**config)
    policy = task.controller.policy(task.seed)
    observations, _ = env.reset(seed=task.seed)
    monitor = Monitor(env)
    decisions = 0
    while env.agents:
        pending = env.pending()
        if pending and policy is not None:
            decisions += len(pending)
            actions = policy(env, observations)
        else:
            actions = {a: 0 for a in env.agents}  # the only action open with nothing pending
            if pending:  # a learned module but a policy-less controller: the script decides
                actions.update({a: env.scripted_action(a) for a in pending})
        observations, _, _, _, _ = env.step(actions)
        if not env.pending():  # a step paused mid-tick has not finished its tick yet
            monitor.tick()
    record = env.episode_record()
    env.close()
    metrics = monitor.metrics(record, decisions)
    return {"status": status_of(metrics), "metrics": metrics, "error": None, "traceback": None}


RecordSink = Callable[[Task, dict[str, Any]], None]


def evaluate(
    controllers: Sequence[Controller],
    scenes: Sequence[Scene],
    seeds: Iterable[int],
    *,
    workers: int = 1,
    backend: str = "serial",
    address: str | None = None,
    on_record: RecordSink | None = None,
) -> list[dict[str, Any]]:
    """Play every (scene, controller, seed); return one record per episode in task order.

    ``backend``: ``serial`` (in this process), ``processes`` (``workers`` processes) or ``ray``
    (a Ray cluster at ``address``, or a local one with ``workers`` CPUs). Records are the same
    whichever backend played them. ``on_record(task, record)`` is called as each one arrives
    (in completion order), e.g. to store it.
    """
    from baselines.backends import run_all
    from baselines.records import make_record

    tasks = tasks_for(controllers, scenes, seeds)
    out: dict[tuple[str, str, int], dict[str, Any]] = {}

    def keep(task: Task, outcome: dict[str, Any]) -> None:
        record = make_record(task, outcome)
        out[task.key] = record
        if on_record is not None:
            on_record(task, record)

    run_all(tasks, keep, workers=workers, backend=backend, address=address)
    return [out[t.key] for t in tasks]
