"""``python -m protocols verify``: explore a script, check its properties, print the verdict
and the shortest counterexample of each finding."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from protocols.errors import ScriptError
from protocols.protocol_set import Script
from protocols.verify.counterexample import records, table, trace
from protocols.verify.explore import Graph, explore, scenes
from protocols.verify.model import System
from protocols.verify.properties import Finding, check, depth
from protocols.verify.timed import TimedSystem

MAX_SIZE = 4


PROPERTIES = (
    "safety",
    "deadlock",
    "completion",
    "progress",
    "unanswered",
    "declared-sends",
    "early-blocked",
)


@dataclass
class Verdict:
    """The outcome over every scene. Each scene's states are their own component (the key
    holds the scene), so scenes are explored and checked one at a time; ``graphs[k]`` is the
    graph of the scene that gave ``findings[k]``, the finding of its property with the
    shortest trace over all scenes."""

    script: str
    timed: bool
    robots: int
    objects: int
    n_max: int
    findings: list[Finding]
    graphs: list[Graph]
    states: int  # over every scene
    seconds: float  # wall-clock, exploring and checking
    cpu_seconds: float
    truncated: bool
    scenes: int
    last: Graph  # the last scene's graph
    reports: list[str] = field(default_factory=list)  # one table per finding
    traces: list[list[dict[str, object]]] = field(default_factory=list)

    @property
    def graph(self) -> Graph:
        """The graph of the first finding, or of the last scene when there is none."""
        return self.graphs[0] if self.graphs else self.last

    @property
    def ok(self) -> bool:
        return not self.findings and not self.truncated

    def summary(self) -> str:
        size = f"N={self.robots} M={self.objects} n<={self.n_max}" + (
            " timed" if self.timed else ""
        )
        if self.truncated:
            verdict = "INCOMPLETE (state limit reached)"
        elif self.findings:
            verdict = "FAIL: " + ", ".join(f.prop for f in self.findings)
        else:
            verdict = "ok"
        return (
            f"{self.script}: {size}: {self.states} states in {self.scenes} scenes, "
            f"{self.seconds:.1f} s (cpu {self.cpu_seconds:.1f} s): {verdict}"
        )


def _check_size(name: str, value: int, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= MAX_SIZE:
        raise ValueError(f"{name} must be an int in {low}..{MAX_SIZE}, got {value!r}")


def verify(
    script: Script,
    robots: int = 2,
    objects: int = 2,
    n_max: int = 2,
    approach_failures: bool = False,
    limit: int = 5_000_000,
    progress: Callable[[str], None] | None = None,
    timed: dict[str, Any] | None = None,
) -> Verdict:
    """Explore every scene of the given size and check every property (``progress``, if
    given, is told each scene's size as it is done). ``timed``: the timed variant's keyword
    arguments (``latency``, ``wait_timeout``, ``blocked_timeout``, ``travel``, ``calm``; see
    :class:`~protocols.verify.timed.TimedSystem`)."""
    _check_size("robots", robots, 1)
    _check_size("objects", objects, 1)
    _check_size("n_max", n_max, 1)
    if n_max > robots:
        raise ValueError(f"n_max ({n_max}) must not exceed robots ({robots}): unsolvable scenes")
    wall, cpu = time.perf_counter(), time.process_time()
    system = (
        System(script, robots, approach_failures)
        if timed is None
        else TimedSystem(script, robots, approach_failures, **timed)
    )
    best: dict[str, tuple[int, Finding, Graph]] = {}
    states, truncated, last, done = 0, False, Graph(), 0
    for scene in scenes(robots, objects, n_max):
        g = explore(system, [scene], limit - states)
        states += len(g.keys)
        done += 1
        for f in check(g, system.behaviour):
            d = depth(g, f.state)
            if f.prop not in best or d < best[f.prop][0]:
                best[f.prop] = (d, f, g)
        if progress is not None:
            progress(f"{scene}: {len(g.keys)} states, {g.seconds:.1f} s")
        last = g
        if g.truncated:
            truncated = True
            break
    chosen = [best[p] for p in PROPERTIES if p in best]
    verdict = Verdict(
        script.name,
        timed is not None,
        robots,
        objects,
        n_max,
        [f for _, f, _ in chosen],
        [g for _, _, g in chosen],
        states,
        time.perf_counter() - wall,
        time.process_time() - cpu,
        truncated,
        done,
        last,
    )
    for f, g in zip(verdict.findings, verdict.graphs, strict=True):
        scene, steps, cycle_from = trace(system, g, f)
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
            (lambda line: print(line, file=sys.stderr, flush=True)) if args.progress else None,
            _timing(args),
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


def _timing(args: argparse.Namespace) -> dict[str, Any] | None:
    given = {
        k: getattr(args, k)
        for k in ("latency", "wait_timeout", "blocked_timeout", "travel", "calm")
        if getattr(args, k) is not None
    }
    if "calm" in given:
        given["calm"] = tuple(x.strip() for x in given["calm"].split(",") if x.strip())
    if not args.timed:
        if given:
            raise ValueError(f"--{next(iter(given)).replace('_', '-')} needs --timed")
        return None
    return given


def replay_gifs(verdict: Verdict, script: str, folder: Path) -> list[str]:
    """Each finding's scene played in the real env with the trace's message order
    (``ost_env.replay``), as a GIF."""
    from ost_env.message_schedule import MessageSchedule  # the env is needed for this only
    from ost_env.replay import replay

    out = []
    for f, recs in zip(verdict.findings, verdict.traces, strict=True):
        config = recs[0]["config"]
        finders = [int(h) for h in config["finders"]]  # type: ignore[index]
        needs = [int(n) for _, n in config["objects"]]  # type: ignore[index]
        path = folder / f"{verdict.script}-{f.prop}.gif"
        schedule = MessageSchedule.from_records(recs)
        rec = replay(script, verdict.robots, finders, needs, path, schedule=schedule)
        outcome = "completed" if rec["completed"] else "not completed"
        out.append(
            f"replayed in the env: {path} ({outcome} after {rec['ticks']} ticks; states at "
            f"the end: {', '.join(rec['final_states'])}; messages held back at the end: "
            f"{rec['held_messages']})"
        )
    return out
