"""A scene's exploration saved while it runs, and taken up again where it was saved
(``verify --checkpoints DIR``): a scene of a hundred million states is hours of cpu, and a run
stopped before the scene ends (killed, out of time, the machine gone) would otherwise lose all
of it.

A checkpoint is one file per scene in DIR, named by a digest of the setting (the results
file's header: script digest, robots, timing, reductions) and the scene, so a checkpoint is
only ever taken up by a run of the same scene under the same setting. The graph explored so far
does not depend on the state limit while it is within it, so a run with another limit takes it
up too, if its states are within that limit (:func:`peek` tells how many it holds).
It holds the graph as the explorer left it between two states (every state found so far, the
edges of those expanded, each state's parent), written atomically (a reader finds the previous
checkpoint or the whole new one), and the time spent on the scene so far. Exploring on from it
gives the graph an uninterrupted run gives, state for state and edge for edge: the
breadth-first queue is the states from ``expanded`` to ``size``, and a state's successors
depend only on its key.

Layout: a JSON header line (format, what the checkpoint is of, the graph's counts, its arrays'
type codes and lengths, the byte length of the parts' JSON), then the parts' JSON (each part's
values in number order, the fairness classes, the initial states, the steps flagged, the
firings seen; JSON arrays stand for tuples, as every key is made of tuples), then the arrays'
bytes in the header's order. The state index is not saved: its hashes are those of one
process, so it is built again on loading.
"""

from __future__ import annotations

import hashlib
import json
from array import array
from pathlib import Path
from typing import IO, Any

from protocols.verify.explore import Graph, Interned

FORMAT = "ost-verify-checkpoint/1"
ARRAYS = ("_rows", "_pstate", "_pstep", "_start", "_to", "_cls")


def path_for(folder: str | Path, setting: dict[str, Any], scene: str) -> Path:
    """Where the checkpoint of ``scene`` under ``setting`` lives in ``folder``."""
    text = json.dumps({"setting": setting, "scene": scene}, sort_keys=True)
    return Path(folder) / f"{hashlib.sha256(text.encode('utf-8')).hexdigest()[:20]}.ckpt"


def _tuples(x: Any, seen: dict[Any, Any]) -> Any:
    """JSON arrays back to tuples, each distinct tuple once (keys share their parts)."""
    if isinstance(x, list):
        t = tuple(_tuples(v, seen) for v in x)
        return seen.setdefault(t, t)
    return x


def save(path: str | Path, g: Graph, of: dict[str, Any], seconds: float, cpu: float) -> Path:
    """Write ``g`` (between two states) to ``path`` atomically; ``of``: what it is of (setting
    and scene), ``seconds`` and ``cpu``: the wall and cpu time spent on the scene so far."""
    from ost_env.atomic import write_with  # the one atomic writer of the project

    small = json.dumps(
        {
            "parts": [p.values for p in g._parts],
            "classes": g._classes.values,
            "initial": g.initial,
            "undeclared": g.undeclared,
            "flagged": g.flagged,
            "fired": sorted(g.fired),
        },
        separators=(",", ":"),
    ).encode("utf-8")
    arrays = [getattr(g, name) for name in ARRAYS]
    head = {
        "format": FORMAT,
        "of": of,
        "seconds": seconds,
        "cpu": cpu,
        "size": g.size,
        "expanded": g.expanded,
        "arrays": [[name, a.typecode, len(a)] for name, a in zip(ARRAYS, arrays, strict=True)],
        "small": len(small),
    }

    def write(handle: IO[bytes]) -> None:
        handle.write(json.dumps(head, sort_keys=True).encode("utf-8") + b"\n")
        handle.write(small)
        for a in arrays:
            a.tofile(handle)

    return write_with(path, write)


def _head(where: Path, handle: IO[bytes]) -> dict[str, Any]:
    try:
        head = json.loads(handle.readline())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"checkpoint {where}: not a checkpoint ({exc}); remove it") from None
    if not isinstance(head, dict) or head.get("format") != FORMAT:
        raise ValueError(f"checkpoint {where}: not a checkpoint of {FORMAT}; remove it")
    return head


def peek(path: str | Path) -> dict[str, Any] | None:
    """The header of the checkpoint at ``path`` (what it is of, ``size``: its states,
    ``expanded``, ``seconds``, ``cpu``), or None if there is no file there."""
    where = Path(path)
    if not where.is_file():
        return None
    with open(where, "rb") as handle:
        return _head(where, handle)


def load(path: str | Path, of: dict[str, Any]) -> tuple[Graph, float] | None:
    """The graph saved at ``path`` (its ``seconds``: the wall time spent on it) and the cpu
    time spent on it, or None if there is no file there; a file that is not a whole checkpoint
    of ``of`` is refused, naming it."""
    where = Path(path)
    if not where.is_file():
        return None
    with open(where, "rb") as handle:
        head = _head(where, handle)
        if head["of"] != json.loads(json.dumps(of)):
            raise ValueError(
                f"checkpoint {where} is of another scene or setting ({head['of']['scene']}); "
                "remove it"
            )
        small = json.loads(handle.read(head["small"]))
        arrays = []
        for name, code, n in head["arrays"]:
            a = array(code, [0]) * n  # read into it: no second copy
            if handle.readinto(memoryview(a).cast("B")) != len(a) * a.itemsize:
                raise ValueError(f"checkpoint {where} ends inside {name}: remove it")
            arrays.append(a)
        if handle.read(1):
            raise ValueError(f"checkpoint {where} has bytes past its arrays: remove it")
    seen: dict[Any, Any] = {}
    g = Graph()
    for values in small["parts"]:
        part = Interned()
        for v in values:
            part.id(_tuples(v, seen))
        g._parts.append(part)
    for c in small["classes"]:
        g._classes.id(_tuples(c, seen))
    g.initial = list(small["initial"])
    g.undeclared = [_tuples(x, seen) for x in small["undeclared"]]
    g.flagged = [_tuples(x, seen) for x in small["flagged"]]
    g.fired = {_tuples(x, seen) for x in small["fired"]}
    for name, a in zip(ARRAYS, arrays, strict=True):
        setattr(g, name, a)
    g.size, g.expanded = int(head["size"]), int(head["expanded"])
    g.seconds = float(head["seconds"])
    g.reindex()
    return g, float(head["cpu"])
