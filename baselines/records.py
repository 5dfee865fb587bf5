"""One episode's record: the key, the full config and its digest, status, metrics, versions.

A record carries a sha256 of its own canonical JSON (``checksum``), so that a stored file that
was torn, truncated or edited is told from a valid one (:func:`check_record`). Nothing in it
depends on where or when it was computed (no wall time, no host): the same episode gives the
same record on every backend.
"""

from __future__ import annotations

import hashlib
import json
import platform
from functools import cache
from importlib import metadata
from typing import TYPE_CHECKING, Any

from ost_env.config import OSTConfig

if TYPE_CHECKING:
    from baselines.runner import Task

SCHEMA = 1
PACKAGES = ("ost-env", "numpy", "pymunk", "pettingzoo", "gymnasium", "lark")


@cache
def versions(extra: tuple[str, ...] = ()) -> dict[str, str]:
    """Versions of the packages an episode's outcome depends on (and ``extra`` ones), and
    Python's."""
    out = {"python": platform.python_version()}
    for name in (*PACKAGES, *extra):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def canonical(value: Any) -> bytes:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


def checksum(record: dict[str, Any]) -> str:
    body = {k: v for k, v in record.items() if k != "checksum"}
    return hashlib.sha256(canonical(body)).hexdigest()


def make_record(task: Task, outcome: dict[str, Any]) -> dict[str, Any]:
    """The record of ``task`` from the outcome :func:`baselines.runner.run_task` returned."""
    config = outcome["config"]
    record: dict[str, Any] = {
        "schema": SCHEMA,
        "scene": task.scene.name,
        "family": task.scene.family,
        "scene_config": dict(task.scene.config),
        "controller": task.controller.name,
        "controller_spec": repr(task.controller),
        "seed": task.seed,
        "config": config,
        "config_digest": OSTConfig.from_dict(config).digest() if config is not None else None,
        "status": outcome["status"],
        "metrics": outcome["metrics"],
        "error": outcome["error"],
        "traceback": outcome["traceback"],
        "versions": versions(),
        "project_version": versions()["ost-env"],
    }
    # through JSON once, so that a record read back from its file equals the one returned
    record = json.loads(canonical(record))
    record["checksum"] = checksum(record)
    return record


def check_record(record: object, key: tuple[str, str, int]) -> str | None:
    """Why ``record`` is not a valid record for ``key`` (scene, controller, seed), or None."""
    if not isinstance(record, dict):
        return "not a JSON object"
    if record.get("schema") != SCHEMA:
        return f"schema {record.get('schema')!r}, expected {SCHEMA}"
    if record.get("checksum") != checksum(record):
        return "checksum does not match the contents"
    found = (record.get("scene"), record.get("controller"), record.get("seed"))
    if found != key:
        return f"holds {found}, expected {key}"
    if record.get("status") not in ("completed", "deadlock", "truncated", "error"):
        return f"unknown status {record.get('status')!r}"
    return None
