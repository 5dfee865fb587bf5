"""The paper's claims (``shared/notes/protocol.md``), each checked against the stored records.

A claim is *reproduced*, *not reproduced* or *inconclusive* by a criterion stated beside it;
a claim the sweep holds no data for is *not tested*. Sweeps over N or M are found in the records
themselves: the hcp scenes that differ only in ``n_robots`` (or ``n_objects``), the largest such
group, so a grid sweep is judged the same way as the standard suite.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.bench.stats import SEED, Estimate, Rate, iqm, ratio
from baselines.bench.tables import Records, completion_time, metric, played

REFERENCE = "hcp"
WITHOUT = "hcp-no-deadlock-handling"


@dataclass(frozen=True)
class Claim:
    claim: str
    verdict: str
    numbers: str
    criterion: str


def sweep_of(records: Records, name: str, controller: str = REFERENCE) -> dict[int, Records]:
    """value of ``name`` -> records of the largest group of ``controller``'s scenes that differ
    only in ``name`` (at least two values), or {}."""
    groups: dict[str, dict[int, Records]] = {}
    for r in played(records):
        if r["controller"] != controller or r["config"] is None:
            continue
        rest = {k: v for k, v in r["scene_config"].items() if k != name}
        key = repr(sorted(rest.items()))
        value = int(r["config"][name])
        groups.setdefault(key, {}).setdefault(value, []).append(r)
    best = max(groups.values(), key=lambda g: (len(g), sum(map(len, g.values()))), default={})
    return dict(sorted(best.items())) if len(best) >= 2 else {}


def deadlock_free(records: Records) -> Claim:
    mine = [r for r in played(records) if r["controller"] == REFERENCE]
    unresolved = Rate(sum(r["metrics"]["deadlocks_unresolved"] > 0 for r in mine), len(mine))
    entered = sum(r["metrics"]["deadlocks_entered"] for r in mine)
    resolved = sum(r["metrics"]["deadlocks_resolved"] for r in mine)
    without = [r for r in played(records) if r["controller"] == WITHOUT]
    stuck = Rate(sum(r["metrics"]["deadlocks_unresolved"] > 0 for r in without), len(without))
    if not mine:
        verdict = "not tested"
    else:
        verdict = "reproduced" if unresolved.events == 0 else "not reproduced"
    numbers = (
        f"hcp: episodes left in a deadlock {unresolved.text()}; {entered} deadlocks entered, "
        f"{resolved} resolved. {WITHOUT}: {stuck.text()} episodes left in a deadlock"
    )
    return Claim(
        "HCP is deadlock-free",
        verdict,
        numbers,
        "no hcp episode ends in a confirmed (oracle) deadlock",
    )


def _times(sweep: dict[int, Records]) -> dict[int, Estimate]:
    return {v: completion_time([rs]) for v, rs in sweep.items()}


def linear_in_objects(records: Records, reps: int = 1000) -> Claim:
    sweep = sweep_of(records, "n_objects")
    title = "Completion time grows linearly with the number of objects M"
    if len(sweep) < 3:
        return Claim(title, "not tested", "", "")
    samples = {
        v: np.asarray(metric(rs, "seconds", completed_only=True), dtype=np.float64)
        for v, rs in sweep.items()
    }
    samples = {v: x for v, x in samples.items() if len(x)}
    if len(samples) < 3:
        return Claim(title, "inconclusive", "fewer than 3 values of M with a completed episode", "")
    m = np.array(list(samples), dtype=np.float64)
    t = np.array([iqm(x) for x in samples.values()])
    slope, intercept = np.polyfit(m, t, 1)
    fitted = slope * m + intercept
    spread = float(((t - t.mean()) ** 2).sum())
    r2 = 1.0 - float(((t - fitted) ** 2).sum()) / spread if spread > 0 else 1.0
    # the curvature, with a stratified bootstrap (each M resampled on its own)
    rng = np.random.default_rng(SEED)
    curves = np.empty(reps)
    for i in range(reps):
        boot = [iqm(x[rng.integers(0, len(x), len(x))]) for x in samples.values()]
        curves[i] = np.polyfit(m, boot, 2)[0]
    low, high = np.percentile(curves, [2.5, 97.5])
    verdict = "reproduced" if low <= 0.0 <= high else "not reproduced"
    shape = "" if verdict == "reproduced" else (" (convex)" if low > 0 else " (concave)")
    numbers = (
        ", ".join(f"M={v}: {iqm(x):.1f} s" for v, x in samples.items())
        + f"; straight line {slope:.1f} s per object + {intercept:.1f} s, R^2 = {r2:.3f}; "
        f"quadratic term {np.polyfit(m, t, 2)[0]:+.3f} s/object^2 "
        f"[{low:+.3f}, {high:+.3f}]{shape}"
    )
    return Claim(
        title,
        verdict,
        numbers,
        "the stratified-bootstrap 95 % CI of the quadratic term of a parabola through the IQM "
        "completion times contains 0",
    )


def waiting_falls_with_n(records: Records) -> Claim:
    from baselines.bench.stats import bootstrap

    sweep = sweep_of(records, "n_robots")
    if len(sweep) < 2:
        return Claim("More robots markedly reduce waiting time", "not tested", "", "")
    waits = {n: bootstrap([metric(rs, "waiting_seconds_per_robot")]) for n, rs in sweep.items()}
    small, large = waits[min(waits)], waits[max(waits)]
    if large.high < small.low:
        verdict = "reproduced"
    elif large.low > small.high:
        verdict = "not reproduced"
    else:
        verdict = "inconclusive"
    numbers = ", ".join(f"N={n}: {e.text()} s" for n, e in waits.items())
    return Claim(
        "More robots markedly reduce waiting time",
        verdict,
        numbers + " (per robot, in WAITING and BLOCKED)",
        f"the 95 % CI at N={max(waits)} lies below the one at N={min(waits)}",
    )


def speedups(records: Records) -> dict[int, Estimate]:
    """N -> speed-up T(N_min) / T(N) of hcp over the N sweep (N_min: the smallest team)."""
    sweep = sweep_of(records, "n_robots")
    if len(sweep) < 2:
        return {}
    base = min(sweep)
    ref = metric(sweep[base], "seconds", completed_only=True)
    return {n: ratio(ref, metric(rs, "seconds", completed_only=True)) for n, rs in sweep.items()}


def superlinear(records: Records) -> Claim:
    s = speedups(records)
    if len(s) < 2:
        return Claim("The speed-up with N is super-linear", "not tested", "", "")
    base, top = min(s), max(v for v, e in s.items() if finite(e.value))
    line = top / base
    e = s[top]
    if e.low > line:
        verdict = "reproduced"
    elif e.high < line:
        verdict = "not reproduced"
    else:
        verdict = "inconclusive"
    numbers = ", ".join(f"N={n}: {v.text(2)} (linear {n / base:.2f})" for n, v in s.items())
    return Claim(
        "The speed-up with N is super-linear",
        verdict,
        numbers,
        f"the 95 % CI of T(N={base}) / T(N={top}) lies above the linear {line:.2f}",
    )


def stable(records: Records) -> Claim:
    mine = [r for r in played(records) if r["controller"] == REFERENCE]
    if not mine:
        return Claim("HCP is stable under different workloads", "not tested", "", "")
    scenes: dict[str, list[dict[str, Any]]] = {}
    for r in mine:
        scenes.setdefault(r["scene"], []).append(r)
    rates = {k: Rate(sum(r["metrics"]["completed"] for r in v), len(v)) for k, v in scenes.items()}
    worst = min(rates, key=lambda k: rates[k].value)
    verdict = "reproduced" if all(r.value >= 0.95 for r in rates.values()) else "not reproduced"
    numbers = f"lowest completion rate: {worst} {rates[worst].text()} over {len(rates)} scenes"
    return Claim(
        "HCP is stable under different workloads",
        verdict,
        numbers,
        "hcp completes >= 95 % of the episodes of every scene (within the scene's max_cycles)",
    )


def check_all(records: Records) -> list[Claim]:
    return [
        deadlock_free(records),
        linear_in_objects(records),
        waiting_falls_with_n(records),
        superlinear(records),
        stable(records),
        Claim(
            "CCP beats HCP in performance and speed-up",
            "not tested",
            "no CCP script is shipped",
            "",
        ),
    ]


def claims_table(claims: Sequence[Claim]) -> str:
    lines = ["| claim | verdict | numbers | criterion |", "|---|---|---|---|"]
    for c in claims:
        lines.append(f"| {c.claim} | **{c.verdict}** | {c.numbers} | {c.criterion} |")
    return "\n".join(lines) + "\n"


def finite(x: float) -> bool:
    return not math.isnan(x)
