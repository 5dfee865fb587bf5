"""``python -m protocols verify``: explore a script, check its properties, print the verdict
and the shortest counterexample of each finding."""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import queue
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from protocols.errors import ScriptError
from protocols.protocol_set import Script
from protocols.verify import checkpoint
from protocols.verify.counterexample import records, table, trace
from protocols.verify.explore import MAX_STATES, Graph, explore, scenes
from protocols.verify.model import System
from protocols.verify.properties import Finding, check
from protocols.verify.results import ResultsFile, Stored, settings
from protocols.verify.timed import TimedSystem
from protocols.verify.world import Scene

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
        shortest trace over all scenes. A scene that passes the state limit is left unfinished
        (``incomplete`` lists it; of its findings, only those a step or a state shows alone are
    kept: safety, declared sends, early-blocked, and deadlocks among its expanded states) and
    the next one is explored; ``complete_depth`` is the least depth to which the unfinished
    scenes were explored whole (every state within that many steps expanded)."""

    script: str
    timed: bool
    robots: int
    objects: int
    n_max: int
    findings: list[Finding]
    graphs: list[Graph]
    states: int  # over every scene
    seconds: float  # wall-clock, exploring and checking
    cpu_seconds: float  # this process's and its workers'
    incomplete: list[str]  # the scenes that passed the state limit
    scenes: int
    last: Graph  # the last scene's graph
    reports: list[str] = field(default_factory=list)  # one table per finding
    traces: list[list[dict[str, object]]] = field(default_factory=list)
    complete_depth: int | None = None  # over the unfinished scenes (None: none unfinished)
    any_timing: bool = False  # timed, with every timeout and journey length at once
    # timed: the env's latency, wait_timeout and blocked_timeout the model ran with (any
    # timing: the least timeouts, 2 x latency + 1), which a replay of a finding uses
    timing: dict[str, int] | None = None
    reused: int = 0  # scenes taken from the results file (``results``), not explored again
    results: str | None = None  # that file
    # with ``stored_only``: the scenes of the size the results file does not hold (not run;
    # ``scenes``, ``states`` and the findings are of the others)
    not_run: list[str] = field(default_factory=list)

    @property
    def graph(self) -> Graph:
        """The graph of the first finding, or of the last scene when there is none."""
        return self.graphs[0] if self.graphs else self.last

    @property
    def truncated(self) -> bool:
        """Whether some scene passed the state limit (its verdict is not known)."""
        return bool(self.incomplete)

    @property
    def ok(self) -> bool:
        """Every scene of the size explored whole (or taken from the file) and clean."""
        return not self.findings and not self.truncated and not self.not_run

    def unfinished(self) -> str:
        """How many scenes passed the state limit, how deep they were explored whole, and what
        the rest gave (``""`` when none did): ``... ; the others: ok`` when nothing was found,
        ``... ; found: PROPS`` when something was (in any scene, finished or not)."""
        if not self.truncated:
            return ""
        if self.findings:
            rest = "; found: " + ", ".join(f.prop for f in self.findings)
        else:
            rest = "" if len(self.incomplete) == self.scenes else "; the others: ok"
        return (
            f"{len(self.incomplete)} of {self.scenes} scenes passed the state limit, each "
            f"explored whole to depth {self.complete_depth} or more{rest}"
        )

    def summary(self) -> str:
        size = f"N={self.robots} M={self.objects} n<={self.n_max}" + (
            " timed" if self.timed else ""
        )
        if self.any_timing:
            size += ", any timing"
        verdict = "FAIL: " + ", ".join(f.prop for f in self.findings) if self.findings else "ok"
        if self.truncated:
            verdict = f"INCOMPLETE ({self.unfinished()})"
        reused = f"; {self.reused} of them from {self.results}" if self.reused else ""
        if self.not_run:
            whole = self.scenes + len(self.not_run)
            verdict = (
                f"PARTIAL ({len(self.not_run)} of the {whole} scenes not run; "
                f"the {self.scenes} run: {verdict})"
            )
        return (
            f"{self.script}: {size}: {self.states} states in {self.scenes} scenes{reused}, "
            f"{self.seconds:.1f} s (cpu {self.cpu_seconds:.1f} s): {verdict}"
        )


PROGRESS_SECONDS = 60.0  # how often a scene being explored tells its states so far
CHECK_NOTICE = 1 << 20  # the states from which a scene says that checking them has begun
UNFINISHED_UNKNOWN = frozenset({"completion", "progress", "unanswered"})
"""Properties an unfinished scene cannot decide: reachability and cycles need the whole graph
(a deadlock is checked among its expanded states only: ``properties.check``)."""


def _scene(objects: Sequence[tuple[int, int]], robots: int, m: int, n_max: int) -> Scene:
    """One scene, checked: per object its subarea (a robot 0..N-1) and n (1..n_max)."""
    given = list(objects)
    if len(given) != m:
        raise ValueError(f"the scene has {len(given)} objects, but objects={m}")
    for item in given:
        ok = isinstance(item, tuple | list) and len(item) == 2
        ok = ok and all(isinstance(v, int) and not isinstance(v, bool) for v in item)
        if not ok or not (0 <= item[0] < robots and 1 <= item[1] <= n_max):
            raise ValueError(
                f"each object of a scene must be (subarea 0..{robots - 1}, n 1..{n_max}), "
                f"got {item!r}"
            )
    ordered = sorted((int(h), int(n)) for h, n in given)  # the order ``scenes`` lists them in
    return Scene(robots, tuple(h for h, _ in ordered), tuple(n for _, n in ordered))


def _chosen(
    robots: int,
    objects: int,
    n_max: int,
    scene: Sequence[tuple[int, int]] | None,
    scene_list: Sequence[Sequence[tuple[int, int]]] | None,
) -> list[Scene]:
    """The scenes to explore: every one of the size, ``scene`` alone, or ``scene_list``'s."""
    if scene is not None:
        if scene_list is not None:
            raise ValueError("give scene or scene_list, not both")
        scene_list = [scene]
    if scene_list is None:
        return scenes(robots, objects, n_max)
    if isinstance(scene_list, str | bytes) or not scene_list:
        raise ValueError(f"scene_list must be a non-empty list of scenes, got {scene_list!r}")
    out: list[Scene] = []
    for one in scene_list:
        found = _scene(one, robots, objects, n_max)
        if found in out:
            raise ValueError(f"scene_list holds the scene {found} twice (objects in any order)")
        out.append(found)
    return out


def parse_scene(text: str) -> list[tuple[int, int]]:
    """``"0:2,1:2"`` (per object, subarea:n) as [(0, 2), (1, 2)]."""
    out = []
    for part in text.split(","):
        pieces = part.strip().split(":")
        if len(pieces) != 2 or not all(p.strip().isdigit() for p in pieces):
            raise ValueError(
                f"--scene takes subarea:n per object, comma-separated (e.g. 0:2,1:2), got {text!r}"
            )
        out.append((int(pieces[0]), int(pieces[1])))
    return out


MAX_LIMIT = MAX_STATES - 2**16
"""The largest state limit: a graph stops growing past it within one state's successors."""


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
    scene: Sequence[tuple[int, int]] | None = None,
    jobs: int = 1,
    results: str | Path | None = None,
    scene_list: Sequence[Sequence[tuple[int, int]]] | None = None,
    stored_only: bool = False,
    checkpoints: str | Path | None = None,
    checkpoint_every: float = 900.0,
) -> Verdict:
    """Explore every scene of the given size (or only ``scene``: per object, its subarea and
    n; or only the scenes of ``scene_list``, each given as ``scene`` is, in that order) and
    check every property; a scene stops at ``limit`` states (``progress``, if given, is told
    first how many scenes there are to explore, then each scene's size as it is done, and,
    while a scene is explored, its states so far about once a minute; with ``jobs`` > 1 the
    workers' lines come back to it through a queue, in this process).
    ``timed``: the timed variant's keyword arguments (``latency``, ``wait_timeout``,
    ``blocked_timeout``, ``travel``, ``calm``, ``any_timing``; see
    :class:`~protocols.verify.timed.TimedSystem`). ``jobs`` > 1 explores that many scenes at
    once in spawned worker processes (the verdict is the same; ``graphs`` is then empty: the
    graphs stay in the workers; call it under ``if __name__ == "__main__":``). ``results``: a
    file that keeps each scene's result as it is done (:mod:`protocols.verify.results`); the
    scenes it already holds for this setting are taken from it, not explored again (their
    cpu time counts in ``cpu_seconds``; ``seconds`` is this run's). ``stored_only``: explore
    nothing; report the scenes ``results`` holds (each whatever state limit it ran under) and
    list the others in ``not_run`` (the verdict is then not ``ok``); ``cpu_seconds`` is then the
    stored scenes' own. ``checkpoints``: a folder where each scene being explored is saved
    about every ``checkpoint_every`` seconds (:mod:`protocols.verify.checkpoint`), so that a
    run stopped mid-scene and started again explores on from there; a scene's checkpoint is
    removed once its result is known."""
    _check_size("robots", robots, 1)
    _check_size("objects", objects, 1)
    _check_size("n_max", n_max, 1)
    if n_max > robots:
        raise ValueError(f"n_max ({n_max}) must not exceed robots ({robots}): unsolvable scenes")
    if isinstance(limit, bool) or not isinstance(limit, int) or not 1 <= limit <= MAX_LIMIT:
        raise ValueError(
            f"limit must be an int in 1..{MAX_LIMIT:,} (states per scene), got {limit!r}"
        )
    chosen_scenes = _chosen(robots, objects, n_max, scene, scene_list)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an int >= 1 (worker processes), got {jobs!r}")
    if not isinstance(stored_only, bool):
        raise ValueError(f"stored_only must be True or False, got {stored_only!r}")
    if (
        isinstance(checkpoint_every, bool)
        or not isinstance(checkpoint_every, int | float)
        or not checkpoint_every > 0
    ):
        raise ValueError(
            f"checkpoint_every must be a number of seconds > 0, got {checkpoint_every!r}"
        )
    if checkpoints is not None and Path(checkpoints).exists() and not Path(checkpoints).is_dir():
        raise ValueError(f"checkpoints must be a folder; {checkpoints} is a file")
    if stored_only and (results is None or not Path(results).is_file()):
        raise ValueError(
            "stored_only (--stored-only) explores nothing and reports the scenes a results file "
            "holds: " + ("give results (that file)" if results is None else f"no file {results}")
        )
    wall, cpu = time.perf_counter(), time.process_time()
    system = _system(script, robots, approach_failures, timed)  # checks the script and timing
    setting = settings(script, robots, approach_failures, _resolved(system), system.reductions)
    book = None if results is None else ResultsFile(results, setting)
    saving = None if checkpoints is None else _Saving(Path(checkpoints), setting, checkpoint_every)
    done: dict[int, _SceneResult] = {}
    todo: list[tuple[int, Scene]] = []
    not_run: list[str] = []
    for k, one in enumerate(chosen_scenes):
        stored = None
        if book is not None:
            stored = book.done.get(str(one)) if stored_only else book.reusable(str(one), limit)
        if stored is not None:
            done[k] = _SceneResult.of(stored)
            if saving is not None and not stored_only:  # known: a save of it is of no use
                saving.path(str(one)).unlink(missing_ok=True)
        elif stored_only:
            not_run.append(str(one))
        else:
            todo.append((k, one))
    for _, one in todo:  # a checkpoint past the limit is refused before anything is explored
        saved = None if saving is None else saving.path(str(one))
        head = None if saved is None else checkpoint.peek(saved)
        if head is not None and head["size"] > limit:
            raise ValueError(
                f"{one}: its checkpoint {saved} holds {head['size']:,} states, past the state "
                f"limit {limit:,}: give a limit of at least that, or remove it"
            )
    reused = sum(r.cpu for r in done.values())
    if progress is not None:
        taken = f", {len(done)} taken from {results}" if done else ""
        if stored_only:
            taken += f", {len(not_run)} not run (stored only)"
        progress(f"{script.name}: {len(todo)} of {len(chosen_scenes)} scenes to explore{taken}")
        for r in done.values():
            _tell(progress, r, f" (from {results})")

    def keep(k: int, r: _SceneResult) -> None:
        done[k] = r
        if book is not None:
            book.add(r.stored(limit))
        _tell(progress, r)

    in_workers = jobs > 1 and len(todo) > 1
    if not in_workers:
        for k, one in todo:
            r = _scene_result(system, script.name, one, limit, True, progress, saving=saving)
            if not r.found and k < len(chosen_scenes) - 1:
                r.graph = None  # kept only where a finding refers to it, and the last
            keep(k, r)
    else:
        context = multiprocessing.get_context("spawn")  # no state of this process is shared
        lines = None if progress is None else context.Queue()  # the workers' progress lines
        with ProcessPoolExecutor(
            min(jobs, len(todo)),
            mp_context=context,
            initializer=_start_worker,
            initargs=(os.getpid(), lines),
        ) as pool:
            told = (PROGRESS_SECONDS, CHECK_NOTICE)
            futures: dict[Future[_SceneResult], int] = {
                pool.submit(
                    _in_worker,
                    (script, robots, approach_failures, timed, limit, k, one, told, saving),
                ): k
                for k, one in todo
            }
            pending, ended = set(futures), set[int]()
            while pending:
                finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                for done_future in finished:
                    r = done_future.result()
                    k = futures[done_future]
                    _pass_on(lines, progress, ended, k)  # its own lines before its result's
                    keep(k, r)
                _pass_on(lines, progress, ended)
    results_list = [done[k] for k in sorted(done)]  # in scene order
    best: dict[str, tuple[int, Finding, str, list[dict[str, object]], Graph | None]] = {}
    for r in results_list:
        for d, f, report, recs in r.found:
            if f.prop not in best or d < best[f.prop][0]:
                best[f.prop] = (d, f, report, recs, r.graph)
    chosen = [best[p] for p in PROPERTIES if p in best]
    cpu_seconds = reused  # stored only: the stored scenes' time alone (reading is no exploring)
    if not stored_only:
        cpu_seconds += time.process_time() - cpu
        cpu_seconds += sum(done[k].cpu for k, _ in todo) if in_workers else 0.0
    verdict = Verdict(
        script.name,
        timed is not None,
        robots,
        objects,
        n_max,
        [f for _, f, _, _, _ in chosen],
        [g for *_, g in chosen if g is not None],
        sum(r.states for r in results_list),
        time.perf_counter() - wall,
        cpu_seconds,
        [r.scene for r in results_list if r.truncated],
        len(results_list),
        (results_list[-1].graph if results_list else None) or Graph(),
    )
    verdict.reused = len(chosen_scenes) - len(todo) - len(not_run)
    verdict.results = None if results is None else str(results)
    verdict.not_run = not_run
    verdict.reports = [report for _, _, report, _, _ in chosen]
    verdict.traces = [recs for _, _, _, recs, _ in chosen]
    if isinstance(system, TimedSystem):
        verdict.any_timing = system.any_timing
        # the env refuses a timeout within the round trip (the verifier does not): its own then
        verdict.timing = {"latency": system.latency} | {
            name: system.timeouts[event]
            for name, event in (
                ("wait_timeout", "wait-timeout"),
                ("blocked_timeout", "blocked-timeout"),
            )
            if system.timeouts[event] >= system.least_timeout
        }
    unfinished = [r.depth for r in results_list if r.truncated]
    verdict.complete_depth = min(unfinished) if unfinished else None
    return verdict


@dataclass
class _SceneResult:
    """One scene explored and checked: its best finding of each property (depth, finding,
    report, trace records) and, in the calling process, its graph."""

    scene: str
    states: int
    seconds: float
    cpu: float
    truncated: bool
    found: list[tuple[int, Finding, str, list[dict[str, object]]]]
    graph: Graph | None
    depth: int  # explored whole to this depth (``Graph.complete_depth``)

    @classmethod
    def of(cls, s: Stored) -> _SceneResult:
        return cls(s.scene, s.states, s.seconds, s.cpu, s.truncated, s.found, None, s.depth)

    def stored(self, limit: int) -> Stored:
        return Stored(
            self.scene,
            self.states,
            self.seconds,
            self.cpu,
            limit,
            self.truncated,
            self.depth,
            self.found,
        )


def _system(
    script: Script, robots: int, approach_failures: bool, timed: dict[str, Any] | None
) -> System:
    if timed is None:
        return System(script, robots, approach_failures)
    return TimedSystem(script, robots, approach_failures, **timed)


def _resolved(system: System) -> dict[str, Any] | None:
    """The timed variant's settings as the system runs them (defaults filled in), or None."""
    if not isinstance(system, TimedSystem):
        return None
    return {
        "latency": system.latency,
        "any_timing": system.any_timing,
        "wait_timeout": system.timeouts["wait-timeout"],
        "blocked_timeout": system.timeouts["blocked-timeout"],
        "travel": system.travel,
        "calm": sorted(system.calm),
    }


@dataclass(frozen=True)
class _Saving:
    """Where and how often the scenes being explored are saved (``checkpoints``)."""

    folder: Path
    setting: dict[str, Any]
    every: float

    def path(self, scene: str) -> Path:
        return checkpoint.path_for(self.folder, self.setting, scene)

    def of(self, scene: str) -> dict[str, Any]:
        return {"setting": self.setting, "scene": scene}


def _scene_result(
    system: System,
    name: str,
    one: Scene,
    limit: int,
    keep: bool,
    progress: Callable[[str], None] | None = None,
    told: tuple[float, int] | None = None,
    saving: _Saving | None = None,
) -> _SceneResult:
    """Explore and check one scene. ``told``: how often its states so far are told and from
    how many states its checking is (``PROGRESS_SECONDS``, ``CHECK_NOTICE`` when None).
    ``saving``: save the scene while it is explored, and explore on from its checkpoint."""
    every, notice = (PROGRESS_SECONDS, CHECK_NOTICE) if told is None else told
    cpu = time.process_time()
    before = 0.0  # the cpu spent on the scene by the runs its checkpoint is of
    resume = None
    ckpt = None if saving is None else saving.path(str(one))
    if saving is not None:
        loaded = checkpoint.load(saving.path(str(one)), saving.of(str(one)))
        if loaded is not None:
            resume, before = loaded
            if progress is not None:
                progress(
                    f"{one}: taken up from {ckpt} at {resume.size} states, "
                    f"{resume.expanded} expanded"
                )
    last = {"told": time.perf_counter(), "saved": time.perf_counter()}

    def so_far(g: Graph, seconds: float) -> None:
        now = time.perf_counter()
        # (explore tells it every ``often`` seconds: no sooner than ``every`` unless it saves)
        if progress is not None and (saving is None or now - last["told"] >= every):
            last["told"] = now
            depth = g.depth(min(g.expanded, g.size - 1))  # the level being expanded
            progress(f"{one}: {g.size} states so far, depth {depth}, {seconds:.0f} s")
        if saving is not None and ckpt is not None and now - last["saved"] >= saving.every:
            spent = before + time.process_time() - cpu
            try:
                checkpoint.save(ckpt, g, saving.of(str(one)), seconds, spent)
            except OSError as exc:  # a full disk stops the saving, not the exploring
                said = f"{one}: not saved to {ckpt} ({exc}); the last save stays"
            else:
                said = f"{one}: saved at {g.size} states to {ckpt}"
            last["saved"] = time.perf_counter()
            if progress is not None:
                progress(f"{said} ({last['saved'] - now:.1f} s)")

    often = every if saving is None else min(every, saving.every)
    g = explore(system, [one], limit, so_far, often, resume)
    if progress is not None and len(g.keys) >= notice:  # checking takes a while too
        progress(f"{one}: {len(g.keys)} states explored in {g.seconds:.0f} s; checking them")
    best: dict[str, tuple[int, Finding]] = {}
    # an unfinished scene's findings hold for the states explored, except the ones that need
    # every successor: deadlocks, completion and bottom components are not known
    for f in check(g, system.behaviour):
        if g.truncated and f.prop in UNFINISHED_UNKNOWN:
            continue
        d = g.depth(f.state)
        if f.prop not in best or d < best[f.prop][0]:
            best[f.prop] = (d, f)
    found = []
    for prop in PROPERTIES:
        if prop in best:
            d, f = best[prop]
            where, steps, cycle_from = trace(system, g, f)
            report = f"{f.prop}: {f.message}\n\n" + table(where, steps, cycle_from)
            found.append((d, f, report, records(name, where, steps)))
    graph = g if keep else None
    if ckpt is not None:
        ckpt.unlink(missing_ok=True)  # the result is known: nothing left to take up
    return _SceneResult(
        str(one),
        len(g.keys),
        g.seconds,
        before + time.process_time() - cpu,
        g.truncated,
        found,
        graph,
        g.complete_depth,
    )


_worker_lines: Any = None
"""In a worker process, the queue its progress lines go back on (None: nobody listens)."""


def _start_worker(parent: int, lines: Any) -> None:
    """A worker's initializer: keep the queue of progress lines (a queue reaches a spawned
    process only this way), and exit once the process that started it is gone (a parent killed
    by a signal would otherwise leave its workers exploring)."""
    global _worker_lines
    _worker_lines = lines

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="follow-parent", daemon=True).start()


def _in_worker(task: tuple[Any, ...]) -> _SceneResult:
    script, robots, approach_failures, timed, limit, k, one, told, saving = task
    system = _system(script, robots, approach_failures, timed)
    lines = _worker_lines
    # each line goes to the caller's callback in its process, then (k, None): the scene's end
    tell = None if lines is None else lambda s: lines.put((k, s))
    r = _scene_result(system, script.name, one, limit, False, tell, told, saving)
    if lines is not None:
        lines.put((k, None))
    return r


def _pass_on(
    lines: Any, progress: Callable[[str], None] | None, ended: set[int], until: int | None = None
) -> None:
    """Give the workers' progress lines on the queue to ``progress``, in the order each worker
    sent them: those waiting, or (``until``: a scene) every line until that scene's end.
    ``ended``: the scenes whose end has been read."""
    if lines is None or progress is None:
        return
    while until not in ended:
        try:
            k, line = lines.get_nowait() if until is None else lines.get(timeout=60.0)
        except queue.Empty:
            if until is None:
                return
            # its end was put before its result was returned: never lost
            raise RuntimeError(f"no end of scene {until}'s progress lines") from None
        if line is None:
            ended.add(k)
        else:
            progress(line)


def to_stderr(line: str) -> None:
    """A progress line on stderr, at once (the CLI's ``--progress``)."""
    print(line, file=sys.stderr, flush=True)


def _tell(progress: Callable[[str], None] | None, r: _SceneResult, where: str = "") -> None:
    if progress is not None:
        mark = " (state limit: unfinished)" if r.truncated else ""
        found = ", ".join(f.prop for _, f, _, _ in r.found)
        so_far = f"ok so far (explored whole to depth {r.depth})"
        verdict = f"FAIL: {found}" if found else (so_far if r.truncated else "ok")
        progress(f"{r.scene}: {r.states} states, {r.seconds:.1f} s{mark}{where}: {verdict}")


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
        given = [parse_scene(text) for text in args.scene or ()]
        objects = args.objects if args.objects is not None else len(given[0]) if given else 2
        n_max = (
            args.n_max
            if args.n_max is not None
            else max((n for one in given for _, n in one), default=2)
        )
        verdict = verify(
            script,
            args.robots,
            objects,
            n_max,
            args.approach_failures,
            args.max_states,
            to_stderr if args.progress else None,
            _timing(args),
            None,
            args.jobs,
            args.results,
            given or None,
            args.stored_only,
            args.checkpoints,
            60.0 * args.checkpoint_minutes,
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
        for k in ("latency", "wait_timeout", "blocked_timeout", "travel", "calm", "any_timing")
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
    (``ost_env.replay``), as a GIF; a timed finding with the latency and timeouts it was
    found with, where the env accepts them."""
    from ost_env.message_schedule import MessageSchedule  # the env is needed for this only
    from ost_env.replay import replay

    out = []
    for f, recs in zip(verdict.findings, verdict.traces, strict=True):
        config = recs[0]["config"]
        finders = [int(h) for h in config["finders"]]  # type: ignore[index]
        needs = [int(n) for _, n in config["objects"]]  # type: ignore[index]
        path = folder / f"{verdict.script}-{f.prop}.gif"
        schedule = MessageSchedule.from_records(recs)
        rec = replay(
            script, verdict.robots, finders, needs, path, schedule=schedule, timing=verdict.timing
        )
        outcome = "completed" if rec["completed"] else "not completed"
        out.append(
            f"replayed in the env: {path} ({outcome} after {rec['ticks']} ticks; states at "
            f"the end: {', '.join(rec['final_states'])}; messages held back at the end: "
            f"{rec['held_messages']})"
        )
    return out
