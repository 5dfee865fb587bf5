"""Builds the observation vectors and the global state from the world and the robots' FSAs.

A robot's row is filled on Python floats (each robot costs the same whatever N is, and on
teams of a few robots this is several times cheaper than numpy's per-call overhead), then the
rows become one array, clipped into the layout's bounds, in two numpy calls. Sensed objects
come from the env's one sensing query of the tick.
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
        self.cols = {name: sl.start for name, sl in layout.slices.items()}
        self.object_size = sum(f.size for f in object_fields())
        self._summaries: dict[
            int, tuple[tuple[int, ...], tuple[tuple[float, float], ...], int]
        ] = {}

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
        c = self.cols
        width, height, speed, sense = p.area_width, p.area_height, p.speed, p.sensing_radius
        c_state, c_time, c_sensed, c_job = c["state"], c["time_in_state"], c["sensed"], c["job"]
        c_partners, c_progress, c_holding = c["partners"], c["subarea_progress"], c["holding"]
        n_max, partner_scale = self.n_max, max(1, self.n_max - 1)
        wait, index, size = self.wait_ticks, self.state_index, self.layout.size
        positions = world.robot_positions.tolist()
        velocities = world.robot_velocities.tolist()
        holding = world.robot_holding.tolist()
        progress = search.progress().tolist()
        indptr = seen.indptr.tolist()
        sensed_ids = seen.indices.tolist()
        object_xy = world.object_positions.tolist() if sensed_ids else []
        object_n = world.object_n.tolist() if sensed_ids else []
        flat: list[float] = []
        for r, agent in enumerate(agents):
            row = [0.0] * size
            x, y = positions[r]
            row[0], row[1] = x / width, y / height
            vx, vy = velocities[r]
            row[2], row[3] = vx / speed, vy / speed
            row[c_state + index.get(agent.state, 0)] = 1.0
            row[c_time] = (tick - agent.entered_tick) / wait
            lo, hi = indptr[r], indptr[r + 1]
            if hi > lo:
                near = []
                for obj in sensed_ids[lo:hi]:
                    ox, oy = object_xy[obj]
                    dx, dy = ox - x, oy - y
                    near.append((dx * dx + dy * dy, obj, dx, dy))
                near.sort()
                for k, (_, obj, dx, dy) in enumerate(near[:SENSED_SLOTS]):
                    base = c_sensed + 4 * k
                    row[base] = 1.0
                    row[base + 1], row[base + 2] = dx / sense, dy / sense
                    row[base + 3] = object_n[obj] / n_max
            memory = agent.memory
            job = memory.job
            if job is not None:
                row[c_job] = 1.0
                row[c_job + 1] = (job.location[0] - x) / width
                row[c_job + 2] = (job.location[1] - y) / height
                row[c_job + 3] = job.n_required / n_max
            if memory.partners:
                row[c_partners] = len(memory.partners) / partner_scale
            if agent.deferred:
                self._deferred(row, agent, x, y, width, height)
            row[c_holding] = 1.0 if holding[r] >= 0 else 0.0
            row[c_progress] = progress[r]
            flat.extend(row)
        # Rounding to float32 first and clipping after gives the same values as clipping in
        # float64 first: the bounds are exact in float32 and rounding is monotonic.
        out = np.array(flat, dtype=np.float32).reshape(len(agents), size)
        return np.clip(out, self.layout.low, self.layout.high, out=out)

    def _deferred(
        self, row: list[float], agent: Agent, x: float, y: float, width: float, height: float
    ) -> None:
        c = self.cols
        # What the deferred messages say changes only when the list does; the nearest request
        # depends on where the robot is now.
        key = tuple([m.id for m in agent.deferred])  # ids are unique within an episode
        cached = self._summaries.get(agent.robot)
        if cached is None or cached[0] != key:
            helps = tuple(
                m.job.location for m in agent.deferred if m.kind == "help" and m.job is not None
            )
            replies = sum(1 for m in agent.deferred if m.kind == "reply")
            cached = self._summaries[agent.robot] = (key, helps, replies)
        _, helps, replies = cached
        row[c["replies"]] = replies / self.n_robots
        if helps:
            best_d = best_dx = best_dy = 0.0
            for i, (hx, hy) in enumerate(helps):
                dx, dy = hx - x, hy - y
                d = dx * dx + dy * dy
                if not i or d < best_d:  # the first of the nearest, as argmin picks it
                    best_d, best_dx, best_dy = d, dx, dy
            row[c["help_requests"]] = len(helps) / self.n_robots
            row[c["help_requests"] + 1] = best_dx / width
            row[c["help_requests"] + 2] = best_dy / height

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
