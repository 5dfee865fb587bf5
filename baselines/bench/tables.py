"""Grouping stored records and the per-(scene, controller) summary the report tabulates."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.bench.stats import Estimate, Rate, bootstrap

Records = list[dict[str, Any]]


def by(records: Iterable[dict[str, Any]], *keys: str) -> dict[tuple[Any, ...], Records]:
    out: dict[tuple[Any, ...], Records] = defaultdict(list)
    for r in records:
        out[tuple(r[k] for k in keys)].append(r)
    return dict(out)


def played(records: Records) -> Records:
    """The records of episodes that ran (errors excluded)."""
    return [r for r in records if r["status"] != "error"]


def metric(records: Records, name: str, completed_only: bool = False) -> list[float]:
    return [
        float(r["metrics"][name])
        for r in played(records)
        if not completed_only or r["metrics"]["completed"]
    ]


def completion_time(strata: Sequence[Records]) -> Estimate:
    """IQM seconds to completion over completed episodes, one stratum per group."""
    return bootstrap([metric(s, "seconds", completed_only=True) for s in strata])


@dataclass(frozen=True)
class Summary:
    scene: str
    family: str
    controller: str
    episodes: int
    errors: int
    completed: Rate
    time: Estimate
    entered: Rate
    unresolved: Rate
    resolution: Estimate
    false_detections: int
    undeclared: int
    declared: int
    waiting: Estimate
    messages: Estimate
    deadlock_messages: float
    stalled: Rate


def summarise(records: Records) -> Summary:
    first = records[0]
    ok = played(records)
    n = len(ok)
    m = [r["metrics"] for r in ok]
    dt = float(first["config"]["dt"]) if first["config"] else 0.1
    resolution = [t * dt for x in m for t in x["resolution_ticks"]]
    return Summary(
        scene=first["scene"],
        family=first["family"],
        controller=first["controller"],
        episodes=len(records),
        errors=len(records) - n,
        completed=Rate(sum(x["completed"] for x in m), n),
        time=completion_time([ok]),
        entered=Rate(sum(x["deadlocks_entered"] > 0 for x in m), n),
        unresolved=Rate(sum(x["deadlocks_unresolved"] > 0 for x in m), n),
        resolution=bootstrap([resolution]),
        false_detections=sum(x["false_detections"] for x in m),
        undeclared=sum(x["deadlocks_undeclared"] for x in m),
        declared=sum(x["deadlocks_declared"] for x in m),
        waiting=bootstrap([[x["waiting_seconds_per_robot"] for x in m]]),
        messages=bootstrap([[x["messages_total"] for x in m]]),
        deadlock_messages=float(np.mean([x["deadlock_messages"] for x in m])) if m else 0.0,
        stalled=Rate(sum(x["stalls"] > 0 for x in m), n),
    )


HEADER = (
    "| scene | controller | episodes | completed | completion time (s) | entered a deadlock "
    "| unresolved at the end | time to resolution (s) | blocked: false / deadlocks "
    "declared / undeclared | waiting per robot (s) | messages | deadlock-handling messages "
    "| stalled |"
)


def summary_table(summaries: Sequence[Summary]) -> str:
    lines = [HEADER, "|" + "---|" * 13]
    for s in summaries:
        errors = f" ({s.errors} errors)" if s.errors else ""
        lines.append(
            f"| {s.scene} | {s.controller} | {s.episodes}{errors} | {s.completed.text()} "
            f"| {s.time.text()} | {s.entered.text()} | {s.unresolved.text()} "
            f"| {s.resolution.text()} | {s.false_detections} / {s.declared} / {s.undeclared} "
            f"| {s.waiting.text()} | {s.messages.text(0)} | {s.deadlock_messages:.1f} "
            f"| {s.stalled.text()} |"
        )
    return "\n".join(lines) + "\n"
