"""A finding's witness as a trace: the shortest path from an initial state (and, for a cycle,
once round it), replayed through the model so that every robot keeps one name throughout.

``table`` prints it (step, robot, state, event, action, next state, messages sent); ``records``
gives it in the env's trace format (``ost_env.trace``: a header, then ``rule`` and ``message``
records, the step standing for the tick), with a ``delivery`` record for each message reaching
its receiver (its ``id``, sender, receiver and kind, and ``fate``: ``handled``, or ``kept`` /
``dropped`` when no rule took it), before the rules that delivery fired: the order
``ost_env.message_schedule`` replays in the env.
"""

from __future__ import annotations

from collections import defaultdict, deque
from dataclasses import dataclass
from typing import Any

from protocols.verify.explore import Graph
from protocols.verify.model import System, Transition
from protocols.verify.properties import Finding
from protocols.verify.world import Scene, least_renaming, rename_objects


@dataclass
class Step:
    tick: int
    transition: Transition  # robot names as in the trace
    names: tuple[int, ...]  # canonical robot -> trace robot, before the step


def path_to(g: Graph, state: int) -> list[tuple[int, int]]:
    """The (state, transition index) pairs of the shortest path to ``state``."""
    out = []
    while (p := g.parent[state]) is not None:
        out.append(p)
        state = p[0]
    return list(reversed(out))


def trace(system: System, g: Graph, finding: Finding) -> tuple[Scene, list[Step], int]:
    """The steps to the witness (then round its cycle); returns the scene (trace names), the
    steps, and the index of the first step of the cycle (len(steps) when there is none).

    The graph holds one key per renaming of interchangeable objects, so the path is walked
    with the objects' own names: each step is the transition of the graph's step renamed back
    (the model's successors are the same up to renaming). A cycle of the graph may then end
    at a renaming of where it began; it is walked round again until a round starts where an
    earlier one did, the rounds before that one joining the path to the cycle."""
    hops = path_to(g, finding.state)
    if finding.step >= 0:
        hops.append((finding.state, finding.step))  # the step that breaks the property
    start = hops[0][0] if hops else finding.state
    cycle_hops = []
    for a, b, c in zip(finding.cycle[:-1], finding.cycle[1:], finding.cycle_classes, strict=True):
        t_index = next(
            k
            for k, t in enumerate(system.successors(g.keys[a]))
            if system.canonical(t.key) == g.keys[b] and t.cls == c
        )
        cycle_hops.append((a, t_index))
    names = tuple(range(system.n))  # canonical name -> trace name
    steps: list[Step] = []
    key0 = g.keys[start]
    scene = Scene(system.n, tuple(names[h] for h in key0[0]), key0[1])
    here = key0  # the state as the trace names its objects (robots: as the graph does)

    def walk(hop: tuple[int, int]) -> None:
        nonlocal here, names
        i, t_index = hop
        t = _own_names(system, g.keys[i], here, list(system.successors(g.keys[i]))[t_index])
        steps.append(Step(len(steps) + 1, t, names))
        here, p = system.canonical_robots_with(t.key)
        inverse = [0] * system.n
        for r, q in enumerate(p):
            inverse[q] = r
        names = tuple(names[inverse[c]] for c in range(system.n))

    for hop in hops:
        walk(hop)
    rounds: list[tuple[Any, tuple[int, ...], int]] = []  # (start, names, first step) per round
    while cycle_hops and not any(k == here and n == names for k, n, _ in rounds):
        rounds.append((here, names, len(steps)))
        for hop in cycle_hops:
            walk(hop)
    if not cycle_hops:
        return scene, steps, len(steps)
    # the steps from the round that began where the walk now stands form a cycle
    first = next(at for k, n, at in rounds if k == here and n == names)
    return scene, steps, first


def _own_names(system: System, rep: Any, here: Any, t: Transition) -> Transition:
    """Transition ``t`` of the graph's state ``rep`` as the step of ``here`` (a renaming of
    ``rep``'s interchangeable objects) that it stands for."""
    if here == rep:
        return t
    s = least_renaming(here, system.object_groups(here))
    if s is None:
        raise RuntimeError("a trace's state is no renaming of the graph's")
    back = [0] * len(s)
    for o, x in enumerate(s):
        back[x] = o
    want = rename_objects(t.key, tuple(back))
    for u in system.successors(here):
        same = u.cls == t.cls or u.cls[0] == t.cls[0] == "transport"  # which object: its key
        if same and u.key == want:
            return u
    raise RuntimeError(f"no step of the trace's state stands for the graph's {t.label}")


def _rename(names: tuple[int, ...], r: int) -> int:
    return names[r] if r >= 0 else r


def table(scene: Scene, steps: list[Step], cycle_from: int) -> str:
    lines = [
        f"scene: {scene}",
        "",
        "| tick | robot | state | event | action | next state | messages sent |",
        "|---|---|---|---|---|---|---|",
    ]
    for k, s in enumerate(steps):
        if k == cycle_from and cycle_from < len(steps):
            lines.append("| | | | *the cycle starts here and repeats forever* | | | |")
        t, n = s.transition, s.names
        sent = ", ".join(f"{m[0]} {n[m[1]]}->{n[m[2]]}" for m in t.sent)
        if not t.firings:
            who = "-" if t.robot < 0 else str(_rename(n, t.robot))
            text = t.label if t.cls[0] == "deliver" else f"world: {t.label}"
            lines.append(f"| {s.tick} | {who} | | {text} | | | {sent} |")
            continue
        for f in t.firings:
            lines.append(
                f"| {s.tick} | {n[f.robot]} | {f.state} | {f.event} ({t.label}) | {f.action} "
                f"| {f.next_state} | {sent} |"
            )
            sent = ""
    return "\n".join(lines) + "\n"


def finders(scene: Scene, steps: list[Step]) -> list[int]:
    """Per object, the robot that first senses it in the trace (its subarea's robot if none
    does): where a replay in the env places it."""
    out = list(scene.homes)
    seen: set[int] = set()
    for s in steps:
        what = s.transition.what
        if what[0] == "sense" and what[2] not in seen:
            seen.add(what[2])
            out[what[2]] = s.names[what[1]]
    return out


def records(script: str, scene: Scene, steps: list[Step]) -> list[dict[str, Any]]:
    """The trace in the env's JSON Lines record format."""
    header = {
        "type": "header",
        "config": {
            "n_robots": scene.n_robots,
            "objects": list(zip(scene.homes, scene.needs, strict=True)),
            "finders": finders(scene, steps),
        },
        "seed": None,
        "script": script,
        "ticks": len(steps),
        "source": "protocols verify",
    }
    out: list[dict[str, Any]] = [header]
    seq = mid = 0
    queues: defaultdict[tuple[int, int], deque[int]] = defaultdict(deque)  # ids in flight
    for s in steps:
        n = s.names
        what = s.transition.what
        if what[0] == "msg":
            sender, receiver = n[what[1]], n[what[2]]
            out.append(
                {"type": "delivery", "tick": s.tick, "id": queues[(sender, receiver)].popleft(),
                 "kind": what[3][0], "sender": sender, "receiver": receiver,
                 "fate": s.transition.fate or "handled"}
            )  # fmt: skip
        for f in s.transition.firings:
            rule = {"type": "rule", "tick": s.tick, "robot": n[f.robot], "module": f.module}
            rule |= {"state": f.state, "event": f.event, "action": f.action}
            out.append(rule | {"next_state": f.next_state, "rule": f.rule, "seq": seq})
            seq += 1
        for m in s.transition.sent:
            job = None if m[3] is None else {"object_id": m[3][0], "owner": n[m[3][1]]}
            out.append(
                {"type": "message", "tick": s.tick, "id": mid, "kind": m[0], "sender": n[m[1]],
                 "receiver": n[m[2]], "job": job, "position": None, "slot": m[4], "seq": mid}
            )  # fmt: skip
            queues[(n[m[1]], n[m[2]])].append(mid)
            mid += 1
    return out
