"""The observation of one robot, built from a single named layout.

Each :class:`Field` is a named slice of the vector; the env card's table is generated from the
same layout (:meth:`Layout.markdown`), so nobody writes ``obs[6:8]``. A later component (e.g. a
learned module's decision options) is added as more fields; existing slices do not move.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces


@dataclass(frozen=True)
class Field:
    name: str
    size: int
    low: float
    high: float
    description: str


class Layout:
    def __init__(self, fields: list[Field]) -> None:
        self.fields = tuple(fields)
        self.slices: dict[str, slice] = {}
        start = 0
        for f in self.fields:
            if f.name in self.slices:
                raise ValueError(f"observation field {f.name!r} appears twice")
            self.slices[f.name] = slice(start, start + f.size)
            start += f.size
        self.size = start
        self.low = np.concatenate([np.full(f.size, f.low, np.float32) for f in self.fields])
        self.high = np.concatenate([np.full(f.size, f.high, np.float32) for f in self.fields])

    def space(self) -> spaces.Box:
        return spaces.Box(self.low, self.high, dtype=np.float32)

    def markdown(self) -> str:
        lines = ["| slice | field | size | range | meaning |", "|---|---|---|---|---|"]
        for f in self.fields:
            s = self.slices[f.name]
            lines.append(
                f"| {s.start}:{s.stop} | `{f.name}` | {f.size} | [{f.low:g}, {f.high:g}]"
                f" | {f.description} |"
            )
        return "\n".join(lines) + "\n"


SENSED_SLOTS = 3
"""How many sensed objects (nearest first) a robot observes."""


def robot_layout(states: tuple[str, ...]) -> Layout:
    """The per-robot layout for a protocol whose states are ``states`` (in script order)."""
    return Layout(
        [
            Field("position", 2, 0.0, 1.0, "own x, y divided by the area's width, height"),
            Field("velocity", 2, -1.0, 1.0, "own velocity divided by top speed"),
            Field("state", len(states), 0.0, 1.0, "one-hot FSA state: " + ", ".join(states)),
            Field(
                "time_in_state", 1, 0.0, 1.0, "ticks in the current state / wait timeout, capped"
            ),
            Field(
                "sensed",
                4 * SENSED_SLOTS,
                -1.0,
                1.0,
                f"for the {SENSED_SLOTS} nearest objects "
                "within sensing range: present, dx, dy (/ sensing radius), n_i / n_max",
            ),
            Field(
                "job", 4, -1.0, 1.0, "committed object: present, dx, dy (/ area size), n_i / n_max"
            ),
            Field("partners", 1, 0.0, 1.0, "helpers accepted for own job / (n_max - 1)"),
            Field(
                "help_requests",
                3,
                -1.0,
                1.0,
                "deferred help requests: count / N, nearest "
                "requester's object dx, dy (/ area size)",
            ),
            Field("replies", 1, 0.0, 1.0, "replies waiting to be handled / N"),
            Field("holding", 1, 0.0, 1.0, "1 if holding an object"),
            Field("subarea_progress", 1, 0.0, 1.0, "fraction of own subarea cells covered"),
        ]
    )


def object_fields() -> list[Field]:
    return [
        Field("location", 2, 0.0, 1.0, "x, y / area size"),
        Field("destination", 2, 0.0, 1.0, "x, y / area size"),
        Field("n_required", 1, 0.0, 1.0, "n_i / n_max"),
        Field("status", 3, 0.0, 1.0, "one-hot: at origin, carried, delivered"),
    ]
