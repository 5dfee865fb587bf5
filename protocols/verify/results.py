"""A verification's results kept scene by scene in a file (``verify --results FILE``), so that a
run that stops (killed, out of time, the machine gone) goes on where it stopped.

The file is JSON Lines: a header with what decides a scene's result (the script's protocol
set, digested; the number of robots; approach failures; the timed variant's settings; the
verifier's reductions, which change a scene's count of states), then
one line per scene done (its name, states, times, the state limit it ran under, whether it
passed it, and its findings with their reports and trace records). It is rewritten whole and
atomically after each scene, so a reader sees every scene done so far or the file as it was.
A run given a file whose header differs refuses it before exploring anything, and a run given
a path where there is no file yet writes its header there at once, so that a run of another
setting started later on the same path is refused then, not after its first scene; a scene the
file holds is taken from it if it finished, or if it passed the same state limit, and
explored again otherwise. The objects and n_max are not in the header: a scene names its
objects, so one file serves every size of one setting (N = 3, M = 3 with n <= 2, then n <= 3).
Runs may share a file: each scene is added under an exclusive lock (``FILE.lock`` beside it,
left in place), after the scenes other runs have written meanwhile are read back in, so every
run's scenes are kept (where locks are not available, as on Windows, one run a file at a time).
A file found replaced, when a scene is added, by one of another setting (or by no results file)
is left as it is: the run keeps the scenes it knows beside it, ``FILE.PID.jsonl``, and stops
with an error naming both.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import hashlib
import json
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from protocols.model import Location
from protocols.protocol_set import Script
from protocols.verify.properties import Finding

try:
    import fcntl
except ImportError:  # not POSIX: no lock
    fcntl = None  # type: ignore[assignment]

FORMAT = "ost-verify-results/1"

Found = tuple[int, Finding, str, list[dict[str, object]]]  # depth, finding, report, records


def _plain(x: Any) -> Any:
    """``x`` as JSON values, sets and mappings sorted, so that equal values give equal text;
    where a construct was written (``Location``) is left out: a comment moved changes no
    result."""
    if isinstance(x, Location):
        return None
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        fields = dataclasses.fields(x)
        return [type(x).__name__, {f.name: _plain(getattr(x, f.name)) for f in fields}]
    if isinstance(x, enum.Enum):
        return [type(x).__name__, x.name]
    if isinstance(x, Mapping):
        items = [[_plain(k), _plain(v)] for k, v in x.items()]
        return sorted(items, key=lambda kv: json.dumps(kv, sort_keys=True))
    if isinstance(x, set | frozenset):
        return sorted((_plain(v) for v in x), key=lambda v: json.dumps(v, sort_keys=True))
    if isinstance(x, tuple | list):
        return [_plain(v) for v in x]
    if x is None or isinstance(x, str | int | float):
        return x
    raise TypeError(f"cannot digest a {type(x).__name__} of a script")


def script_digest(script: Script) -> str:
    """A SHA-256 of the protocol set the verifier runs (its rules, declarations, behaviours),
    the same for the same script in any process."""
    text = json.dumps(_plain(script.default), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def settings(
    script: Script,
    robots: int,
    approach_failures: bool,
    timed: Mapping[str, Any] | None,
    reductions: Mapping[str, Any],
) -> dict[str, Any]:
    """The header of a results file: what, besides the scene, decides a scene's result (the
    reductions change its count of states, not its verdict)."""
    return {
        "format": FORMAT,
        "script": script.name,
        "script_sha256": script_digest(script),
        "robots": robots,
        "approach_failures": approach_failures,
        "timed": None if timed is None else {k: _plain(v) for k, v in sorted(timed.items())},
        "reductions": dict(sorted(reductions.items())),
    }


@dataclasses.dataclass
class Stored:
    """One scene's result as the file keeps it."""

    scene: str
    states: int
    seconds: float
    cpu: float
    limit: int
    truncated: bool
    depth: int
    found: list[Found]


def _finding(d: Mapping[str, Any]) -> Finding:
    def tup(v: Any) -> Any:
        return tuple(tup(x) for x in v) if isinstance(v, list) else v

    return Finding(
        str(d["prop"]),
        str(d["message"]),
        int(d["state"]),
        tuple(int(s) for s in d["cycle"]),
        tup(d["cycle_classes"]),
        int(d["step"]),
    )


def _line(r: Stored) -> str:
    found = [
        {"depth": d, "finding": dataclasses.asdict(f), "report": report, "records": recs}
        for d, f, report, recs in r.found
    ]
    body = dataclasses.asdict(r) | {"found": found}
    return json.dumps(body, sort_keys=True)


def _stored(d: Mapping[str, Any]) -> Stored:
    found: list[Found] = [
        (int(x["depth"]), _finding(x["finding"]), str(x["report"]), list(x["records"]))
        for x in d["found"]
    ]
    return Stored(
        str(d["scene"]),
        int(d["states"]),
        float(d["seconds"]),
        float(d["cpu"]),
        int(d["limit"]),
        bool(d["truncated"]),
        int(d["depth"]),
        found,
    )


def read(path: str | Path) -> tuple[dict[str, Any], dict[str, Stored]]:
    """The header and the scenes of the results file at ``path``, as they are (no setting to
    check them against: :class:`ResultsFile` does that)."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    where = f"results file {path}"
    try:
        head = json.loads(lines[0]) if lines else None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{where}, line 1: not a results header ({exc})") from None
    if not isinstance(head, dict) or head.get("format") != FORMAT:
        raise ValueError(
            f"{where}, line 1: not a results file of this verifier (format {FORMAT}); "
            "give another path, or remove it"
        )
    done: dict[str, Stored] = {}
    for n, text in enumerate(lines[1:], start=2):
        try:
            r = _stored(json.loads(text))
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{where}, line {n}: not a scene's result ({exc!r})") from None
        done[r.scene] = r
    return head, done


def _same_setting(path: Path, head: Mapping[str, Any], header: Mapping[str, Any]) -> None:
    """Refuse the results file at ``path`` (header ``head``) unless it is of ``header``'s
    setting, naming what differs."""
    differ = [k for k in header if head.get(k) != header[k]]
    if differ:
        said = "; ".join(
            f"{k}: the file has {json.dumps(head.get(k))}, this run {json.dumps(header[k])}"
            for k in differ
        )
        raise ValueError(
            f"results file {path} was written by another setting ({said}); a file of another "
            "setting is not taken: give another path, or remove it"
        )


class ResultsFile:
    """The scenes done so far under one setting (``header``), kept in ``path``."""

    def __init__(self, path: str | Path, header: dict[str, Any]) -> None:
        self.path = Path(path)
        self.header = header
        self.done: dict[str, Stored] = {}
        self._added: dict[str, Stored] = {}  # the scenes this run has added
        from ost_env.atomic import write_text  # the one atomic writer of the project

        if self.path.exists():  # read without the lock: a file is only ever replaced whole
            self.done = self._read()
            return
        with self._locked():  # a new file is claimed for this setting before any scene is run
            if self.path.exists():
                self.done = self._read()
            else:
                write_text(self.path, json.dumps(self.header, sort_keys=True) + "\n")

    def _read(self) -> dict[str, Stored]:
        """The scenes the file holds, its header checked against this run's."""
        head, done = read(self.path)
        _same_setting(self.path, head, self.header)
        return done

    def reusable(self, scene: str, limit: int) -> Stored | None:
        """The stored result of ``scene`` if it stands for a run at ``limit``: finished, or
        stopped at the same limit."""
        r = self.done.get(scene)
        if r is None or (r.truncated and r.limit != limit):
            return None
        return r

    def add(self, r: Stored) -> None:
        """Keep ``r`` and rewrite the file atomically, with every scene this run has read from
        it and those other runs on the file have added since (this run's own result of a scene
        wins), so that a file removed mid-run comes back with all of them."""
        from ost_env.atomic import write_text  # the one atomic writer of the project

        with self._locked():
            self._added[r.scene] = r
            try:
                theirs = self._read() if self.path.exists() else {}
            except ValueError as exc:  # replaced meanwhile by a file it must not overwrite
                mine = self.done | self._added  # every scene this run knows of its setting
                kept = write_text(self.aside(), self._text(mine))
                said = f"{exc}; the {len(mine)} scenes this run knows of its setting kept in {kept}"
                raise ValueError(said) from None
            # the scenes read before stay too: a file removed meanwhile loses none of them
            self.done = self.done | theirs | self._added
            write_text(self.path, self._text(self.done))

    def aside(self) -> Path:
        """Where this run keeps its scenes if the file was replaced by one it must not
        overwrite (``FILE.PID.jsonl`` beside it): a results file of its own setting."""
        return self.path.with_name(f"{self.path.stem}.{os.getpid()}{self.path.suffix}")

    def _text(self, scenes: Mapping[str, Stored]) -> str:
        lines = [json.dumps(self.header, sort_keys=True)]
        return "\n".join(lines + [_line(x) for x in scenes.values()]) + "\n"

    @contextlib.contextmanager
    def _locked(self) -> Iterator[None]:
        """Hold the file's lock (``FILE.lock``), shared by every run on the file."""
        if fcntl is None:
            yield
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path.with_name(self.path.name + ".lock"), "a") as handle:
            fcntl.flock(handle, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)


def merge(into: str | Path, sources: list[str | Path]) -> list[str]:
    """Add to the results file ``into`` the scenes of the ``sources`` (results files of the
    same setting) that it lacks, or holds unfinished where a source has them finished; the file
    is rewritten atomically, its scenes in name order, under its lock. A scene two files hold
    finished with other states or findings is an error (the same setting explores a scene to
    the same graph), and so is a file of another setting; nothing is written then. Returns the
    scenes added."""
    head, _ = read(into)
    book = ResultsFile(into, head)  # checks nothing more: the file's own header
    added: list[str] = []
    with book._locked():
        head, merged = read(into)  # as it is now, under the lock
        for source in sources:
            theirs_head, theirs = read(source)
            _same_setting(Path(source), theirs_head, head)
            for name, r in sorted(theirs.items()):
                mine = merged.get(name)
                if mine is not None and not mine.truncated and not r.truncated:
                    if (mine.states, _line_found(mine)) != (r.states, _line_found(r)):
                        raise ValueError(
                            f"{name}: {into} has {mine.states:,} states, {source} "
                            f"{r.states:,} (or other findings): not one setting's results"
                        )
                    continue
                if mine is None or (mine.truncated and not r.truncated):
                    merged[name] = r
                    added.append(name)
        from ost_env.atomic import write_text  # the one atomic writer of the project

        write_text(into, book._text(dict(sorted(merged.items()))))
    return added


def _line_found(r: Stored) -> list[tuple[str, str, int]]:
    """What a scene found, for comparing two results of it: each finding's property, message
    and depth."""
    return [(f.prop, f.message, d) for d, f, _, _ in r.found]
