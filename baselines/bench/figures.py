"""The report's matplotlib figures (PNG, Agg backend: no display needed).

Points are IQMs, bars their stratified-bootstrap 95 % CIs; rates show the rule-of-three or
Wilson bounds of :class:`baselines.bench.stats.Rate`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from baselines.bench.claims import REFERENCE, WITHOUT, speedups, sweep_of
from baselines.bench.stats import Estimate, bootstrap
from baselines.bench.tables import Records, Summary, completion_time, metric
from ost_env.atomic import write_with


def _errorbar(ax: Any, xs: Sequence[float], es: Sequence[Estimate], **kw: Any) -> None:
    ys = [e.value for e in es]
    lo = [e.value - e.low for e in es]
    hi = [e.high - e.value for e in es]
    ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", capsize=3, **kw)


def _save(fig: Any, path: Path) -> Path:
    write_with(path, lambda handle: fig.savefig(handle, format="png", dpi=110))
    plt.close(fig)
    return path


def time_vs_robots(records: Records, path: Path) -> Path | None:
    controllers = sorted({r["controller"] for r in records})
    if not sweep_of(records, "n_robots"):
        return None
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for c in controllers:
        sweep = sweep_of(records, "n_robots", controller=c)
        if sweep:
            _errorbar(left, list(sweep), [completion_time([rs]) for rs in sweep.values()], label=c)
    left.set(xlabel="robots N", ylabel="completion time (s, IQM)", title="Completion time vs N")
    left.legend()
    s = speedups(records)
    ns = list(s)
    _errorbar(right, ns, list(s.values()), label=f"{REFERENCE} speed-up T(N={ns[0]}) / T(N)")
    right.plot(ns, [n / ns[0] for n in ns], "k--", label="linear N / N_min")
    right.set(xlabel="robots N", ylabel="speed-up", title="Speed-up vs the smallest team")
    right.legend()
    fig.tight_layout()
    return _save(fig, path)


def time_vs_objects(records: Records, path: Path) -> Path | None:
    sweep = sweep_of(records, "n_objects")
    if not sweep:
        return None
    fig, ax = plt.subplots(figsize=(5, 4))
    _errorbar(ax, list(sweep), [completion_time([rs]) for rs in sweep.values()], label=REFERENCE)
    ax.set(xlabel="objects M", ylabel="completion time (s, IQM)", title="Completion time vs M")
    ax.legend()
    fig.tight_layout()
    return _save(fig, path)


def waiting_vs_robots(records: Records, path: Path) -> Path | None:
    sweep = sweep_of(records, "n_robots")
    if not sweep:
        return None
    fig, ax = plt.subplots(figsize=(5, 4))
    waits = [bootstrap([metric(rs, "waiting_seconds_per_robot")]) for rs in sweep.values()]
    _errorbar(ax, list(sweep), waits, label=REFERENCE)
    ax.set(
        xlabel="robots N",
        ylabel="time in WAITING + BLOCKED per robot (s, IQM)",
        title="Waiting time vs N",
    )
    ax.legend()
    fig.tight_layout()
    return _save(fig, path)


def deadlock_rates(summaries: Sequence[Summary], path: Path) -> Path:
    """Per scene and controller: episodes that entered a deadlock, and that ended in one."""
    scenes = sorted({s.scene for s in summaries})
    controllers = sorted({s.controller for s in summaries})
    width = 0.8 / max(1, len(controllers))
    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(scenes)), 4))
    for j, c in enumerate(controllers):
        for i, scene in enumerate(scenes):
            found = [s for s in summaries if s.scene == scene and s.controller == c]
            if not found:
                continue
            s = found[0]
            x = i + (j - (len(controllers) - 1) / 2) * width
            low, high = s.unresolved.bounds()
            ax.bar(x, s.entered.value, width, color=f"C{j}", alpha=0.35)
            ax.bar(x, s.unresolved.value, width, color=f"C{j}", label=c if i == 0 else None)
            ax.errorbar(
                x,
                s.unresolved.value,
                yerr=[[s.unresolved.value - low], [high - s.unresolved.value]],
                color="k",
                capsize=2,
            )
    ax.set_xticks(range(len(scenes)), scenes, rotation=30, ha="right")
    ax.set(ylabel="fraction of episodes", title="Deadlocks: entered (light), unresolved (dark)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def message_cost(summaries: Sequence[Summary], path: Path) -> Path | None:
    """Messages per episode with and without deadlock handling, on the same scenes."""
    pairs = [
        (a, b)
        for a in summaries
        for b in summaries
        if a.scene == b.scene and a.controller == REFERENCE and b.controller == WITHOUT
    ]
    if not pairs:
        return None
    fig, ax = plt.subplots(figsize=(max(5, 1.5 * len(pairs)), 4))
    for i, (a, b) in enumerate(pairs):
        ax.bar(i - 0.2, b.messages.value, 0.4, color="C1", label=WITHOUT if i == 0 else None)
        ax.bar(i + 0.2, a.messages.value, 0.4, color="C0", label=REFERENCE if i == 0 else None)
        ax.bar(
            i + 0.2,
            a.deadlock_messages,
            0.4,
            color="C3",
            label="hcp: isblocked / notblocked / blocked (mean)" if i == 0 else None,
        )
    ax.set_xticks(range(len(pairs)), [a.scene for a, _ in pairs])
    ax.set(ylabel="messages per episode (IQM)", title="Message cost of deadlock handling")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)
