"""The event trace of an episode: every fired rule and every message, as JSON Lines.

Enabled with ``record_trace=True``. Records are ordered by tick; within a tick, messages sent
come after the rules whose actions sent them. Each line is one JSON object with a ``"type"`` of
``"rule"`` or ``"message"``. Together with the config and the seed (the header line), it is
enough to inspect an episode, and to replay it: same config and seed give the same trace.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ost_env.atomic import write_text

if TYPE_CHECKING:
    from ost_env.env import OSTParallelEnv


def records(env: OSTParallelEnv) -> list[dict[str, Any]]:
    """The trace so far: a header, then rule firings and messages merged by tick."""
    if not env.config.record_trace:
        raise ValueError("this env does not record its trace; build it with record_trace=True")
    out: list[tuple[int, int, dict[str, Any]]] = []
    for i, firing in enumerate(env.manager.engine.firings):
        out.append((firing.tick, 0, {"type": "rule", **asdict(firing), "seq": i}))
    for message in env.channel.log:
        job = None if message.job is None else asdict(message.job)
        out.append(
            (
                message.sent_tick,
                1,
                {
                    "type": "message",
                    "tick": message.sent_tick,
                    "id": message.id,
                    "kind": message.kind,
                    "sender": message.sender,
                    "receiver": message.receiver,
                    "job": job,
                    "position": message.position,
                    "slot": message.slot,
                    "seq": message.id,
                },
            )
        )
    out.sort(key=lambda item: (item[0], item[1], item[2]["seq"]))
    header = {
        "type": "header",
        "config": env.config.to_dict(),
        "seed": env.seed_used,
        "script": env.script.name,
        "ticks": env.tick,
    }
    return [header] + [record for _, _, record in out]


def write_jsonl(env: OSTParallelEnv, path: str | os.PathLike[str]) -> Path:
    """Write the trace as JSON Lines, atomically."""
    lines = (json.dumps(r, sort_keys=True) for r in records(env))
    return write_text(path, "\n".join(lines) + "\n")


def read_jsonl(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    with open(path, encoding="utf-8") as handle:
        return [json.loads(line) for line in handle if line.strip()]
