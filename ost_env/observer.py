"""Builds the observation vectors and the global state from the world and the robots' FSAs.

What each robot's FSA says (state, time in it, job, partners, deferred messages) is gathered
in Python, a few values per robot; one compiled kernel (:mod:`ost_env.capabilities.jit`) fills
the rows from them and from the world (position, velocity, the nearest sensed objects, holding,
subarea progress), and two numpy calls round them to float32 and clip them into the layout's
bounds. Sensed objects come from the env's one sensing query of the tick.
"""

from __future__ import annotations

from array import array
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ost_env.capabilities.jit import kernel, scalars
from ost_env.capabilities.sensing import Neighbours
from ost_env.modules.search import SearchModule
from ost_env.observation import SENSED_SLOTS, Layout, object_fields
from ost_env.world.physics import World
from protocols.agent import Agent
from protocols.messages import Message
from protocols.model import State

_COLUMNS = ("time_in_state", "sensed", "job", "partners", "replies", "help_requests",
            "holding", "subarea_progress")  # fmt: skip
"""The row's columns the kernel fills, in the order of its ``cols`` argument."""

_AGENT_VALUES = 11
"""Per robot, what its FSA and search module say (gathered in Python): state column, time in
state, job flag, job x, y and n, partners, deferred flag, replies, help requests, subarea
progress."""

_NO_HELPS = array("d", (0.0, 0.0))  # a buffer numpy can view when no robot has a help request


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
        self._col_array = np.array([self.cols[name] for name in _COLUMNS], dtype=np.int64)
        self._low = np.ascontiguousarray(layout.low, dtype=np.float32)
        self._high = np.ascontiguousarray(layout.high, dtype=np.float32)
        self.object_size = sum(f.size for f in object_fields())
        self._summaries: dict[int, tuple[list[Message], int, array[float]]] = {}

    def observe(
        self,
        world: World,
        agents: Sequence[Agent],
        search: SearchModule,
        tick: int,
        seen: Neighbours,
    ) -> NDArray[np.float32]:
        """One row per robot, float32, clipped into the layout's bounds (a fresh array)."""
        c_state, wait, index = self.cols["state"], self.wait_ticks, self.state_index
        positions = world.robot_positions
        progress = search.progress_of
        vals: list[float] = []
        helps = array("d")  # every robot's deferred help requests' objects: x, y, ...
        bounds = [0]  # robot r's are helps[2 * bounds[r] : 2 * bounds[r + 1]]
        for r, agent in enumerate(agents):
            memory = agent.memory
            job = memory.job
            vals += (c_state + index.get(agent.state, 0), (tick - agent.entered_tick) / wait)
            if job is None:
                vals += (0.0, 0.0, 0.0, 0.0)
            else:
                vals += (1.0, job.location[0], job.location[1], job.n_required)
            vals.append(len(memory.partners))
            if agent.deferred:
                replies, where = self._deferred(agent)
                vals += (1.0, replies, len(where) // 2)
                helps += where
            else:
                vals += (0.0, 0.0, 0.0)
            vals.append(progress(r))
            bounds.append(len(helps) // 2)
        p, n_max, n = world.params, self.n_max, self.n_robots
        consts = scalars(p, ("observer", n_max, n), lambda: (
            p.area_width, p.area_height, p.speed, p.sensing_radius, n_max, max(1, n_max - 1), n,
        ))  # fmt: skip
        return _rows(
            positions,
            world.robot_velocities,
            world.robot_holding,
            seen.indptr,
            seen.indices,
            world.object_positions,
            world.object_n,
            np.frombuffer(array("d", vals)),
            np.frombuffer(helps or _NO_HELPS),
            np.frombuffer(array("q", bounds), dtype=np.int64),
            consts,
            self._col_array,
            self._low,
            self._high,
        )

    def _deferred(self, agent: Agent) -> tuple[int, array[float]]:
        """The replies among the deferred messages, and the objects of the help requests (x, y,
        ...). Recomputed only when the list changes (compared element by element, by identity
        first: a C loop)."""
        cached = self._summaries.get(agent.robot)
        if cached is None or cached[0] != agent.deferred:
            where = array("d")
            for m in agent.deferred:
                if m.kind == "help" and m.job is not None:
                    where.extend(m.job.location)
            replies = sum(1 for m in agent.deferred if m.kind == "reply")
            cached = self._summaries[agent.robot] = (list(agent.deferred), replies, where)
        return cached[1], cached[2]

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


@kernel
def _rows(
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    held: NDArray[np.int64],
    indptr: NDArray[np.int64],
    indices: NDArray[np.int64],
    obj: NDArray[np.float64],
    obj_n: NDArray[np.int64],
    vals: NDArray[np.float64],
    helps: NDArray[np.float64],
    bounds: NDArray[np.int64],
    consts: NDArray[np.float64],
    cols: NDArray[np.int64],
    low: NDArray[np.float32],
    high: NDArray[np.float32],
) -> NDArray[np.float32]:
    """The robots' rows (``vals``: _AGENT_VALUES per robot, flat): each is built in float64,
    then rounded to float32 and
    clipped into [low, high] (rounding first and clipping after gives the same values as
    clipping in float64 first: the bounds are exact in float32 and rounding is monotonic)."""
    width, height, speed, sense, n_max, partner_scale, n_robots = (
        consts[0], consts[1], consts[2], consts[3], consts[4], consts[5], consts[6]
    )  # fmt: skip
    c_time, c_sensed, c_job, c_partners, c_replies, c_help, c_holding, c_progress = (
        cols[0], cols[1], cols[2], cols[3], cols[4], cols[5], cols[6], cols[7]
    )  # fmt: skip
    near_d = np.empty(max(1, indices.shape[0]))
    near_k = np.empty(max(1, indices.shape[0]), dtype=np.int64)
    out = np.empty((pos.shape[0], low.shape[0]), dtype=np.float32)
    row = np.empty(low.shape[0])
    for r in range(pos.shape[0]):
        row[:] = 0.0
        x = pos[r, 0]
        y = pos[r, 1]
        row[0] = x / width
        row[1] = y / height
        row[2] = vel[r, 0] / speed
        row[3] = vel[r, 1] / speed
        v = vals[r * _AGENT_VALUES : (r + 1) * _AGENT_VALUES]
        row[np.int64(v[0])] = 1.0
        row[c_time] = v[1]
        # The SENSED_SLOTS nearest sensed objects, nearest first (ties: the lower id first).
        c = 0
        for s in range(indptr[r], indptr[r + 1]):
            k = indices[s]
            dx = obj[k, 0] - x
            dy = obj[k, 1] - y
            d = dx * dx + dy * dy
            t = c
            while t > 0 and near_d[t - 1] > d:  # insertion sort, stable: ids come ascending
                near_d[t] = near_d[t - 1]
                near_k[t] = near_k[t - 1]
                t -= 1
            near_d[t] = d
            near_k[t] = k
            c += 1
        for t in range(min(c, SENSED_SLOTS)):
            k = near_k[t]
            base = c_sensed + 4 * t
            row[base] = 1.0
            row[base + 1] = (obj[k, 0] - x) / sense
            row[base + 2] = (obj[k, 1] - y) / sense
            row[base + 3] = obj_n[k] / n_max
        if v[2] != 0.0:
            row[c_job] = 1.0
            row[c_job + 1] = (v[3] - x) / width
            row[c_job + 2] = (v[4] - y) / height
            row[c_job + 3] = v[5] / n_max
        if v[6] != 0.0:
            row[c_partners] = v[6] / partner_scale
        if v[7] != 0.0:
            row[c_replies] = v[8] / n_robots
            if v[9] != 0.0:  # the first of the nearest requests' objects, as argmin picks it
                best_d = best_dx = best_dy = 0.0
                for h in range(bounds[r], bounds[r + 1]):
                    dx = helps[2 * h] - x
                    dy = helps[2 * h + 1] - y
                    d = dx * dx + dy * dy
                    if h == bounds[r] or d < best_d:
                        best_d, best_dx, best_dy = d, dx, dy
                row[c_help] = v[9] / n_robots
                row[c_help + 1] = best_dx / width
                row[c_help + 2] = best_dy / height
        row[c_holding] = 1.0 if held[r] >= 0 else 0.0
        row[c_progress] = v[10]
        for c in range(row.shape[0]):
            f = np.float32(row[c])
            out[r, c] = low[c] if f < low[c] else (high[c] if f > high[c] else f)
    return out
