"""Builds the observation vectors and the global state from the world and the robots' FSAs."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.sensing import objects_within
from ost_env.modules.search import SearchModule
from ost_env.observation import SENSED_SLOTS, Layout, object_fields
from ost_env.world.physics import World
from protocols.agent import Agent
from protocols.model import State


class Observer:
    def __init__(self, layout: Layout, states: Sequence[State], n_max: int, wait_ticks: int,
                 n_robots: int) -> None:
        self.layout = layout
        self.state_index = {s: i for i, s in enumerate(states)}
        self.n_max = max(n_max, 1)
        self.wait_ticks = max(wait_ticks, 1)
        self.n_robots = n_robots
        s = layout.slices
        self._s = (s["position"], s["velocity"], s["state"], s["time_in_state"], s["sensed"],
                   s["job"], s["partners"], s["help_requests"], s["replies"], s["holding"],
                   s["subarea_progress"])
        self.object_size = sum(f.size for f in object_fields())

    def observe(self, world: World, agents: Sequence[Agent], search: SearchModule,
                tick: int) -> NDArray[np.float32]:
        """One row per robot, float32, clipped into the layout's bounds."""
        p = world.params
        n = world.n_robots
        scale = np.array([p.area_width, p.area_height])
        out = np.zeros((n, self.layout.size), dtype=np.float64)
        (pos_s, vel_s, state_s, time_s, sensed_s, job_s, partners_s, help_s, replies_s,
         holding_s, progress_s) = self._s
        positions = world.robot_positions
        out[:, pos_s] = positions / scale
        out[:, vel_s] = world.robot_velocities / p.speed
        out[:, progress_s.start] = search.progress()
        live = world.object_status != 2
        hits = objects_within(positions, world.object_positions, world.object_radii,
                              p.sensing_radius, live)
        obj_pos = world.object_positions
        obj_n = world.object_n
        for r, agent in enumerate(agents):
            row = out[r]
            row[state_s.start + self.state_index.get(agent.state, 0)] = 1.0
            row[time_s.start] = min(1.0, (tick - agent.entered_tick) / self.wait_ticks)
            ids = hits.of(r)
            if len(ids):
                d = obj_pos[ids] - positions[r]
                order = np.argsort(d[:, 0] ** 2 + d[:, 1] ** 2, kind="stable")[:SENSED_SLOTS]
                for k, idx in enumerate(order):
                    base = sensed_s.start + 4 * k
                    row[base] = 1.0
                    row[base + 1: base + 3] = d[idx] / p.sensing_radius
                    row[base + 3] = obj_n[ids[idx]] / self.n_max
            memory = agent.memory
            if memory.job is not None:
                j = memory.job
                row[job_s.start] = 1.0
                row[job_s.start + 1] = (j.location[0] - positions[r, 0]) / p.area_width
                row[job_s.start + 2] = (j.location[1] - positions[r, 1]) / p.area_height
                row[job_s.start + 3] = j.n_required / self.n_max
            row[partners_s.start] = len(memory.partners) / max(1, self.n_max - 1)
            if agent.deferred:
                helps = [m for m in agent.deferred if m.kind == "help" and m.job is not None]
                replies = sum(1 for m in agent.deferred if m.kind == "reply")
                row[replies_s.start] = replies / self.n_robots
                if helps:
                    row[help_s.start] = len(helps) / self.n_robots
                    locs = np.array([m.job.location for m in helps if m.job is not None])
                    d = locs - positions[r]
                    k = int(np.argmin(d[:, 0] ** 2 + d[:, 1] ** 2))
                    row[help_s.start + 1: help_s.start + 3] = d[k] / scale
            row[holding_s.start] = 1.0 if world.holding(r) is not None else 0.0
        np.clip(out, self.layout.low, self.layout.high, out=out)
        return out.astype(np.float32)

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
