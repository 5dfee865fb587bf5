"""The sweep's store: one JSON file per (scene, controller, seed), written atomically.

Layout: ``DIR/records/SCENE/CONTROLLER/SEED.json``. A file is written to a temp file beside it
and renamed over it (:func:`ost_env.atomic.write_with`), so a sweep killed at any moment leaves
each record whole or absent. On resume a record is kept if it passes
:func:`baselines.records.check_record` (its checksum, its key) and was made for the same full
config (its digest); anything else is reported and recomputed. Temp files a kill left behind
are removed when the store opens.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from baselines.records import check_record
from baselines.runner import Task, episode_config
from ost_env.atomic import write_text
from ost_env.config import OSTConfig


@dataclass
class Plan:
    """What a sweep still has to run, and why the rest is skipped or redone."""

    todo: list[Task] = field(default_factory=list)
    kept: int = 0
    corrupt: list[str] = field(default_factory=list)


class Store:
    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.records = self.root / "records"

    def path(self, key: tuple[str, str, int]) -> Path:
        scene, controller, seed = key
        return self.records / scene / controller / f"{seed}.json"

    def clean(self) -> int:
        """Remove the temp files of writes that a kill interrupted; returns how many."""
        stale = list(self.records.glob("*/*/.*.tmp")) if self.records.is_dir() else []
        for p in stale:
            p.unlink(missing_ok=True)
        return len(stale)

    def read(self, key: tuple[str, str, int]) -> tuple[dict[str, Any] | None, str | None]:
        """(record, None) if the stored record is valid, (None, why) if not; (None, None)
        if there is none."""
        p = self.path(key)
        if not p.exists():
            return None, None
        try:
            record = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            return None, f"unreadable ({type(exc).__name__})"
        why = check_record(record, key)
        return (None, why) if why else (record, None)

    def plan(self, tasks: Sequence[Task], retry_errors: bool = False) -> Plan:
        out = Plan()
        for task in tasks:
            record, why = self.read(task.key)
            if record is not None:
                digest = OSTConfig.from_dict(episode_config(task)).digest()
                if record["status"] == "error":
                    if not retry_errors:
                        out.kept += 1
                        continue
                elif record["config_digest"] != digest:
                    why = "made for another config (digest differs)"
                else:
                    out.kept += 1
                    continue
            if why:
                out.corrupt.append(f"{self.path(task.key)}: {why}")
            out.todo.append(task)
        return out

    def write(self, record: dict[str, Any]) -> Path:
        key = (record["scene"], record["controller"], record["seed"])
        return write_text(self.path(key), json.dumps(record, indent=1, sort_keys=True) + "\n")

    def write_manifest(self, manifest: dict[str, Any]) -> Path:
        return write_text(self.root / "sweep.json", json.dumps(manifest, indent=2) + "\n")

    def all(self) -> Iterator[dict[str, Any]]:
        """Every valid record in the store (invalid files are skipped: see :meth:`invalid`)."""
        for p in sorted(self.records.glob("*/*/*.json")):
            key = _key_of(p)
            if key is None:
                continue
            record, _ = self.read(key)
            if record is not None:
                yield record

    def invalid(self) -> list[str]:
        out = []
        for p in sorted(self.records.glob("*/*/*.json")):
            key = _key_of(p)
            why = "file name is not SEED.json" if key is None else self.read(key)[1]
            if why:
                out.append(f"{p}: {why}")
        return out


def _key_of(p: Path) -> tuple[str, str, int] | None:
    if not p.stem.isdigit():
        return None
    return (p.parent.parent.name, p.parent.name, int(p.stem))
