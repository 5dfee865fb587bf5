"""The decision channel: the learned modules' decision points, as the robots' actions.

It owns what a policy sees of a pending decision (the observation's decision fields and its
action mask), checks a step's actions against the masks before anything changes, and turns each
action into the choice the paused module resumes with. With no learned module it is inert: the
spaces are the plain ``Box`` observation and ``Discrete(1)``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ost_env.config import OSTConfig
from ost_env.decision_space import (
    COOPERATION_KINDS,
    KINDS,
    MOTION_KIND,
    OPTION_FEATURES,
    ActionLayout,
    option_rows,
)
from ost_env.observation import Field, Layout
from ost_env.validation import check_agents
from protocols.decisions import DecisionPoint
from protocols.model import ActionKind
from protocols.protocol_set import Script

if TYPE_CHECKING:
    from ost_env.env import OSTParallelEnv

Batch = list[DecisionPoint]
"""The learned decisions a step answers: one cooperation decision, or the search or motion
decisions of every robot concerned in that phase of the tick."""


def check_learnable(script: Script, config: OSTConfig) -> None:
    """Raise ValueError if a learned module has no decision points for some of its robots."""
    for module, robots in config.learned_modules:
        if module != "cooperation":
            continue  # search and motion decide in every script this env runs
        for robot in robots:
            ps = script.protocol_for(robot)
            ms = next((m for m in ps.module_sets if m.module == module), None)
            if ms is None or not any(r.action.kind is ActionKind.DECIDE for r in ms.rules):
                raise ValueError(
                    f"learned_modules: robot {robot}'s {module} module set in script "
                    f"{script.name!r} ({ps.name}) takes no decisions (no M- action), so there "
                    f"is nothing for a policy to decide"
                )


def decision_fields(k: int, cells: int = 0) -> list[Field]:
    """The observation fields a learned module adds (``cells``: a learned search module's)."""
    fields = [
        Field(
            "decision",
            len(KINDS),
            0.0,
            1.0,
            "one-hot kind of the pending learned decision (all 0: none): " + ", ".join(KINDS),
        ),
        Field(
            "options",
            k * OPTION_FEATURES,
            -1.0,
            1.0,
            f"the {k} best options of a pending cooperation decision, each: present, object "
            "dx, dy (/ area), n_i / n_max, other robot dx, dy (/ area), age (/ wait timeout), "
            "is itself",
        ),
        Field("needed", 1, 0.0, 1.0, "select-partner: helpers still needed / (n_max - 1)"),
        Field(
            "target",
            3,
            -1.0,
            1.0,
            "the navigation target the FSA chose: present, dx, dy (/ area)",
        ),
    ]
    if cells:
        fields += [
            Field("subarea", 4, 0.0, 1.0, "own subarea x0, y0, x1, y1 (/ area size)"),
            Field(
                "coverage",
                cells,
                0.0,
                1.0,
                "own cells (row-major, rows along the subarea's longer side): 1 if covered",
            ),
        ]
    return fields


def mask_key(actions: ActionLayout) -> str | None:
    """The observation key of the discrete mask. PettingZoo's convention (and its test kit's
    sampler) reads ``obs["action_mask"]`` as the mask of the action space itself, so that key is
    used only when the action space is the ``Discrete``; beside motion's velocity the mask covers
    the ``"decision"`` part and is ``"decision_mask"``; motion alone has nothing to mask."""
    if not actions.discrete:
        return None
    return "decision_mask" if actions.motion else "action_mask"


class DecisionChannel:
    def __init__(self, config: OSTConfig, base: Layout, cells: int) -> None:
        self.config = config
        self.base = base
        learned = config.learned
        self.active = bool(learned)
        self.actions = ActionLayout(set(learned), config.decision_options, cells)
        self.k = config.decision_options
        self.pending: dict[int, DecisionPoint] = {}
        self._noop = config.illegal_action == "noop"
        if not self.active:
            self.layout = base
            self.observation_space: spaces.Space[Any] = base.space()
            self.action_space: spaces.Space[Any] = spaces.Discrete(1)
            return
        self.cells = cells if "search" in learned else 0
        self.layout = Layout([*base.fields, *decision_fields(self.k, self.cells)])
        self.mask_key = mask_key(self.actions)
        entries: dict[str, spaces.Space[Any]] = {"observation": self.layout.space()}
        if self.mask_key is not None:
            entries[self.mask_key] = spaces.Box(0, 1, (self.actions.n,), np.int8)
        self.observation_space = spaces.Dict(entries)
        self.action_space = self.actions.space()

    def clear(self) -> None:
        self.pending = {}

    # -- what a policy sees ----------------------------------------------------------------
    def mask(self, robot: int) -> NDArray[np.int8]:
        return self.actions.mask(self.pending.get(robot))

    def kind_index(self, robot: int) -> int:
        point = self.pending.get(robot)
        return -1 if point is None else KINDS.index(point.kind)

    def observe(self, rows: NDArray[np.float32], env: OSTParallelEnv) -> dict[str, Any]:
        names = env.possible_agents
        if not self.active:  # rows is this step's own array: each agent gets a row of it
            return dict(zip(names, rows, strict=True))
        p = env.world.params
        size = (p.area_width, p.area_height)
        n_max = max(env.config.largest_n, 1)
        wait = max(env.config.wait_timeout_ticks, 1)
        positions = env.world.robot_positions.tolist()
        goals = env.motion.goals.tolist()
        active = env.motion.active.tolist()
        extra: list[float] = []
        for r in range(len(names)):
            point = self.pending.get(r)
            kind = [0.0] * len(KINDS)
            if point is not None:
                kind[KINDS.index(point.kind)] = 1.0
            extra += kind
            here = (positions[r][0], positions[r][1])
            extra += option_rows(point, self.k, here, size, n_max, wait, env.tick)
            needed = point.needed if point is not None and point.kind in COOPERATION_KINDS else 0
            extra.append(needed / max(1, n_max - 1))
            if active[r]:
                gx, gy = goals[r]
                extra += [1.0, (gx - here[0]) / size[0], (gy - here[1]) / size[1]]
            else:
                extra += [0.0, 0.0, 0.0]
            if self.cells:
                x0, y0, x1, y1 = env.rects[r].tolist()
                extra += [x0 / size[0], y0 / size[1], x1 / size[0], y1 / size[1]]
                extra += env.search.covered_of(r).astype(np.float64).tolist()
        width = len(extra) // len(names)
        more = np.array(extra, dtype=np.float32).reshape(len(names), width)
        full = np.concatenate([rows, more], axis=1)
        np.clip(full, self.layout.low, self.layout.high, out=full)
        key = self.mask_key
        if key is None:
            return {a: {"observation": full[i].copy()} for i, a in enumerate(names)}
        return {a: {"observation": full[i].copy(), key: self.mask(i)} for i, a in enumerate(names)}

    # -- actions ---------------------------------------------------------------------------
    def scripted_action(self, robot: int) -> Any:
        point = self.pending.get(robot)
        return self._compose(robot, point, None if point is None else point.scripted)

    def _compose(self, robot: int, point: DecisionPoint | None, choice: object) -> Any:
        """The action (of this env's action space) that carries ``choice`` for ``point``."""
        a = self.actions
        velocity = np.zeros(2, dtype=np.float64)
        decision = 0
        if point is not None and point.kind == MOTION_KIND:
            velocity = np.array(choice, dtype=np.float64)
        elif point is not None:
            decision = a.encode(point, choice)
        if a.motion and a.discrete:
            return {"decision": decision, "velocity": velocity}
        return velocity if a.motion else decision

    def check(self, agents: Sequence[str], actions: object) -> dict[int, object]:
        """Validate every agent's action against its space and mask (ValueError or TypeError
        naming the agent, before anything changes); the choices for the pending decisions."""
        if not isinstance(actions, Mapping):
            raise TypeError(f"actions must be a dict agent -> action, got {type(actions)}")
        check_agents(agents, actions)
        choices: dict[int, object] = {}
        for name in agents:
            robot = int(name.rsplit("_", 1)[1])
            choice = self._choice(name, robot, actions[name])
            if robot in self.pending:
                choices[robot] = choice
        return choices

    def _choice(self, name: str, robot: int, action: object) -> object:
        a = self.actions
        point = self.pending.get(robot)
        decision: object = 0
        velocity: object = None
        if a.motion and a.discrete:
            if not isinstance(action, Mapping) or set(action) != {"decision", "velocity"}:
                raise ValueError(
                    f"action of {name} must be a dict with keys 'decision' and 'velocity', "
                    f"got {action!r}"
                )
            decision, velocity = action["decision"], action["velocity"]
        elif a.motion:
            velocity = action
        else:
            decision = action
        if a.motion:
            vel = _velocity(name, velocity)
            if point is not None and point.kind == MOTION_KIND:
                if vel is None:
                    if not self._noop:
                        raise ValueError(
                            f"velocity of {name} must be 2 finite numbers in [-1, 1], got "
                            f"{velocity!r}"
                        )
                    return point.scripted
                return vel
            if vel is None and not self._noop:
                raise ValueError(
                    f"velocity of {name} must be 2 finite numbers in [-1, 1], got {velocity!r}"
                )
        index = _index(decision)
        mask = a.mask(point if point is not None and point.kind != MOTION_KIND else None)
        if index is None or not 0 <= index < a.n or not mask[index]:
            if self._noop:
                return None if point is None else point.scripted
            open_ = np.flatnonzero(mask).tolist()
            what = "no decision is pending" if point is None else f"{point.kind} is pending"
            raise ValueError(
                f"action of {name} is {decision!r}, not open in its action mask ({what}; open: "
                f"{open_})"
            )
        if point is None or point.kind == MOTION_KIND:
            return None
        return a.decode(point, index)


def _index(action: object) -> int | None:
    if isinstance(action, np.ndarray) and action.shape == () and action.dtype.kind in "iu":
        return int(action)
    if isinstance(action, int | np.integer) and not isinstance(action, bool | np.bool_):
        value = int(action)
        return value if -(2**63) <= value < 2**63 else None
    return None


def _velocity(name: str, value: object) -> tuple[float, float] | None:
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    if v.shape != (2,) or not np.isfinite(v).all() or np.abs(v).max() > 1.0:
        return None
    return (float(v[0]), float(v[1]))
