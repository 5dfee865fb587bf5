"""The grid form of ``ost-bench run``: scenes from the cartesian product of swept settings.

Every option takes a comma-separated list; integers also take ranges (``0-99``). A scene is
named after its values (``n3-m12-k3-a10x10-l1-tauto-pindex``), so that two grids that share a
scene share its records.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from baselines.runner import Scene
from ost_env.config import PRIORITY_RULES


def int_list(text: str, what: str, low: int = 0) -> list[int]:
    """``"2,3"``, ``"0-99"`` or ``"0-9,20"`` -> ints, each once, in order."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part[1:]:
                a, b = part.split("-", 1)
                lo, hi = int(a), int(b)
                if hi < lo:
                    raise ValueError
                out.extend(range(lo, hi + 1))
            else:
                out.append(int(part))
        except ValueError:
            raise ValueError(
                f"{what}: {part!r} is not an integer or a range A-B (A <= B), in {text!r}"
            ) from None
    bad = [v for v in out if v < low]
    if bad:
        raise ValueError(f"{what} must be >= {low}, got {bad[0]} in {text!r}")
    if len(set(out)) != len(out):
        raise ValueError(f"{what} names a value twice in {text!r}")
    return out


def areas(text: str) -> list[tuple[float, float]]:
    """``"10,12x8"`` -> [(10, 10), (12, 8)] (metres; WIDTHxHEIGHT or one side of a square)."""
    out = []
    for part in text.split(","):
        sides = part.strip().lower().split("x")
        try:
            values = [float(s) for s in sides]
        except ValueError:
            values = []
        if len(values) not in (1, 2) or any(not v > 0 for v in values):
            raise ValueError(
                f"--area: {part!r} must be SIDE or WIDTHxHEIGHT in metres (e.g. 10 or 12x8)"
            )
        out.append((values[0], values[-1]))
    return out


def timeouts(text: str) -> list[tuple[int | None, int | None]]:
    """``"auto,300:12"`` -> [(None, None), (300, 12)]: WAIT:BLOCKED ticks, ``auto`` = default."""
    out: list[tuple[int | None, int | None]] = []
    for part in text.split(","):
        part = part.strip()
        pieces = ["auto", "auto"] if part == "auto" else part.split(":")
        try:
            if len(pieces) != 2:
                raise ValueError
            pair = tuple(None if p == "auto" else int(p) for p in pieces)
        except ValueError:
            raise ValueError(
                f"--timeouts: {part!r} must be auto or WAIT:BLOCKED ticks (each an int or auto)"
            ) from None
        out.append((pair[0], pair[1]))
    return out


def priorities(text: str) -> list[str]:
    out = [p.strip() for p in text.split(",")]
    for p in out:
        if p not in PRIORITY_RULES:
            raise ValueError(f"--priority: {p!r} is not one of {', '.join(PRIORITY_RULES)}")
    return out


@dataclass(frozen=True)
class Grid:
    robots: list[int]
    objects: list[int]
    n_max: list[int]
    areas: list[tuple[float, float]]
    latency: list[int]
    timeouts: list[tuple[int | None, int | None]]
    priority: list[str]
    max_cycles: int

    def scenes(self) -> list[Scene]:
        """One scene per combination; ValueError (naming the combination) for an invalid one,
        e.g. an object needing more robots than the team has."""
        out = []
        for n, m, k, (w, h), lat, (wt, bt), pr in itertools.product(
            self.robots,
            self.objects,
            self.n_max,
            self.areas,
            self.latency,
            self.timeouts,
            self.priority,
        ):
            t = "auto" if wt is None and bt is None else f"{wt or 'auto'}:{bt or 'auto'}"
            name = f"n{n}-m{m}-k{k}-a{w:g}x{h:g}-l{lat}-t{t.replace(':', '_')}-p{pr}"
            config = {
                "n_robots": n,
                "n_objects": m,
                "n_max": k,
                "area_width": w,
                "area_height": h,
                "latency": lat,
                "wait_timeout": wt,
                "blocked_timeout": bt,
                "priority": pr,
                "max_cycles": self.max_cycles,
            }
            try:
                out.append(Scene(name, config, "grid"))
            except ValueError as exc:
                raise ValueError(f"grid scene {name}: {exc}") from None
        return out
