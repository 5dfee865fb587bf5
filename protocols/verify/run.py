"""``python -m protocols verify``: explore a script, check its properties, print the verdict
and the shortest counterexample of each finding."""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, field
from pathlib import Path

from protocols.errors import ScriptError
from protocols.protocol_set import Script
from protocols.verify.counterexample import records, table, trace
from protocols.verify.explore import Graph, explore, scenes
from protocols.verify.model import System
from protocols.verify.properties import Finding, check

MAX_SIZE = 4


@dataclass
class Verdict:
    script: str
    robots: int
    objects: int
    n_max: int
    graph: Graph
    findings: list[Finding]
    reports: list[str] = field(default_factory=list)  # one table per finding
    traces: list[list[dict[str, object]]] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.findings and not self.graph.truncated

    def summary(self) -> str:
        g = self.graph
        size = f"N={self.robots} M={self.objects} n<={self.n_max}"
        if g.truncated:
            verdict = "INCOMPLETE (state limit reached)"
        elif self.findings:
            verdict = "FAIL: " + ", ".join(f.prop for f in self.findings)
        else:
            verdict = "ok"
        return f"{self.script}: {size}: {len(g.keys)} states, {g.seconds:.1f} s: {verdict}"


def _check_size(name: str, value: int, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= MAX_SIZE:
        raise ValueError(f"{name} must be an int in {low}..{MAX_SIZE}, got {value!r}")


def verify(
    script: Script,
    robots: int = 2,
    objects: int = 2,
    n_max: int = 2,
    approach_failures: bool = False,
    limit: int = 2_000_000,
) -> Verdict:
    """Explore every scene of the given size and check every property."""
    _check_size("robots", robots, 1)
    _check_size("objects", objects, 1)
    _check_size("n_max", n_max, 1)
    if n_max > robots:
        raise ValueError(f"n_max ({n_max}) must not exceed robots ({robots}): unsolvable scenes")
    system = System(script, robots, approach_failures)
    graph = explore(system, scenes(robots, objects, n_max), limit)
    findings = check(graph, system.behaviour)
    verdict = Verdict(script.name, robots, objects, n_max, graph, findings)
    for f in findings:
        scene, steps, cycle_from = trace(system, graph, f)
        verdict.reports.append(f"{f.prop}: {f.message}\n\n" + table(scene, steps, cycle_from))
        verdict.traces.append(records(script.name, scene, steps))
    return verdict


def write_traces(verdict: Verdict, folder: Path) -> list[Path]:
    """Each counterexample as JSON Lines in the env's trace format, written atomically."""
    from ost_env.atomic import write_text  # the one atomic writer of the project

    out = []
    for f, recs in zip(verdict.findings, verdict.traces, strict=True):
        path = folder / f"{verdict.script}-{f.prop}.jsonl"
        text = "\n".join(json.dumps(r, sort_keys=True) for r in recs) + "\n"
        out.append(write_text(path, text))
    return out


def main(args: argparse.Namespace) -> int:
    from protocols.loader import load

    try:
        script = load(args.script)
        verdict = verify(
            script,
            args.robots,
            args.objects,
            args.n_max,
            args.approach_failures,
            args.max_states,
        )
    except (ScriptError, ValueError) as exc:
        print(exc)
        return 2
    for report in verdict.reports:
        print(report)
    if args.trace_dir is not None:
        for path in write_traces(verdict, Path(args.trace_dir)):
            print(f"counterexample trace: {path}")
    if args.gif is not None:
        for line in replay_gifs(verdict, args.script, Path(args.gif)):
            print(line)
    print(verdict.summary())
    return 0 if verdict.ok else 1


def replay_gifs(verdict: Verdict, script: str, folder: Path) -> list[str]:
    """Each finding's scene played in the real env (``ost_env.replay``), as a GIF."""
    from ost_env.replay import replay  # the env is needed for this only

    out = []
    for f, recs in zip(verdict.findings, verdict.traces, strict=True):
        objects = recs[0]["config"]["objects"]  # type: ignore[index]
        homes = [int(h) for h, _ in objects]
        needs = [int(n) for _, n in objects]
        path = folder / f"{verdict.script}-{f.prop}.gif"
        rec = replay(script, verdict.robots, homes, needs, path)
        outcome = "completed" if rec["completed"] else "not completed"
        out.append(
            f"replayed in the env: {path} ({outcome} after {rec['ticks']} ticks; states at "
            f"the end: {', '.join(rec['final_states'])})"
        )
    return out
