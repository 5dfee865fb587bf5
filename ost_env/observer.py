"""Builds the observation vectors and the global state from the world and the robots' FSAs.

Every field is filled for all robots at once with array operations; only robots holding
deferred messages take a per-robot step. Sensed objects come from the env's one sensing query of
the tick, ranked per robot by distance with one sort over all hits.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.sensing import Neighbours
from ost_env.modules.search import SearchModule
from ost_env.observation import SENSED_SLOTS, Layout, object_fields
from ost_env.world.physics import World
from protocols.agent import Agent
from protocols.model import State


class Observer:
    def __init__(
        self, layout: Layout, states: Sequence[State], n_max: int, wait_ticks: int, n_robots: int
    ) -> None:
        self.layout = layout
        self.state_index = {s: i for i, s in enumerate(states)}
        self.n_max = max(n_max, 1)
        self.wait_ticks = max(wait_ticks, 1)
        self.n_robots = n_robots
        s = layout.slices
        self.cols = {name: s[name].start for name in s}
        self.object_size = sum(f.size for f in object_fields())
        self._rows = np.arange(n_robots)

    def observe(
        self,
        world: World,
        agents: Sequence[Agent],
        search: SearchModule,
        tick: int,
        seen: Neighbours,
    ) -> NDArray[np.float32]:
        """One row per robot, float32, clipped into the layout's bounds (a fresh array)."""
        p = world.params
        n = world.n_robots
        c = self.cols
        out = np.zeros((n, self.layout.size), dtype=np.float64)
        positions = world.robot_positions
        out[:, c["position"]] = positions[:, 0] / p.area_width
        out[:, c["position"] + 1] = positions[:, 1] / p.area_height
        out[:, c["velocity"] : c["velocity"] + 2] = world.robot_velocities / p.speed
        out[:, c["subarea_progress"]] = search.progress()
        out[:, c["holding"]] = world.robot_holding >= 0
        index = self.state_index
        state = [index.get(a.state, 0) for a in agents]
        entered = [a.entered_tick for a in agents]
        out[self._rows, c["state"] + np.array(state)] = 1.0
        out[:, c["time_in_state"]] = (tick - np.array(entered)) / self.wait_ticks
        jobs = [
            (r, a.memory.job, len(a.memory.partners))
            for r, a in enumerate(agents)
            if a.memory.job is not None or a.memory.partners
        ]
        if jobs:
            rows = np.array([r for r, _, _ in jobs])
            table = np.array(
                [
                    (0.0, 0.0, 0.0, 0.0)
                    if j is None
                    else (1.0, j.location[0], j.location[1], j.n_required)
                    for _, j, _ in jobs
                ]
            )
            base = c["job"]
            present = table[:, 0] > 0
            out[rows, base] = table[:, 0]
            out[rows, base + 1] = np.where(
                present, (table[:, 1] - positions[rows, 0]) / p.area_width, 0.0
            )
            out[rows, base + 2] = np.where(
                present, (table[:, 2] - positions[rows, 1]) / p.area_height, 0.0
            )
            out[rows, base + 3] = table[:, 3] / self.n_max
            out[rows, c["partners"]] = np.array([k for _, _, k in jobs]) / max(1, self.n_max - 1)
        self._sensed(out, world, positions, seen)
        for r, agent in enumerate(agents):
            if agent.deferred:
                self._deferred(out[r], agent, positions[r], p.area_width, p.area_height)
        np.clip(out, self.layout.low, self.layout.high, out=out)
        return out.astype(np.float32)

    def _sensed(
        self,
        out: NDArray[np.float64],
        world: World,
        positions: NDArray[np.float64],
        hits: Neighbours,
    ) -> None:
        if not world.n_objects:
            return
        p = world.params
        counts = hits.counts()
        if not counts.any():
            return
        rows = np.repeat(np.arange(len(counts)), counts)
        ids = hits.indices
        d = world.object_positions[ids] - positions[rows]
        order = np.lexsort((ids, d[:, 0] ** 2 + d[:, 1] ** 2, rows))
        rows, ids, d = rows[order], ids[order], d[order]
        starts = np.repeat(np.cumsum(counts) - counts, counts)
        rank = np.arange(len(rows)) - starts
        keep = rank < SENSED_SLOTS
        rows, ids, d, rank = rows[keep], ids[keep], d[keep], rank[keep]
        base = self.cols["sensed"] + 4 * rank
        out[rows, base] = 1.0
        out[rows, base + 1] = d[:, 0] / p.sensing_radius
        out[rows, base + 2] = d[:, 1] / p.sensing_radius
        out[rows, base + 3] = world.object_n[ids] / self.n_max

    def _deferred(
        self,
        row: NDArray[np.float64],
        agent: Agent,
        here: NDArray[np.float64],
        width: float,
        height: float,
    ) -> None:
        c = self.cols
        helps = [m.job.location for m in agent.deferred if m.kind == "help" and m.job is not None]
        replies = sum(1 for m in agent.deferred if m.kind == "reply")
        row[c["replies"]] = replies / self.n_robots
        if helps:
            row[c["help_requests"]] = len(helps) / self.n_robots
            d = np.array(helps) - here
            k = int(np.argmin(d[:, 0] ** 2 + d[:, 1] ** 2))
            row[c["help_requests"] + 1] = d[k, 0] / width
            row[c["help_requests"] + 2] = d[k, 1] / height

    def objects(self, world: World) -> NDArray[np.float32]:
        """One row per object: location, destination, n_i / n_max, status one-hot."""
        p = world.params
        scale = np.array([p.area_width, p.area_height])
        m = world.n_objects
        out = np.zeros((m, self.object_size), dtype=np.float64)
        if m:
            out[:, 0:2] = world.object_positions / scale
            out[:, 2:4] = world.object_destinations / scale
            out[:, 4] = world.object_n / self.n_max
            out[np.arange(m), 5 + world.object_status.astype(np.int64)] = 1.0
        np.clip(out, 0.0, 1.0, out=out)
        return out.astype(np.float32)
