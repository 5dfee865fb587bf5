"""The environment's configuration: one frozen, keyword-only, validated dataclass.

Build it directly, or from a dict with :meth:`OSTConfig.from_dict` (unknown keys are rejected
with the list of valid ones). :meth:`OSTConfig.digest` is a stable hash for sweeps. Every field
has a valid range (see each field, :data:`ost_env.world.params.RANGES` and
:mod:`ost_env.config_checks`); a value outside it raises ValueError naming the field and the
range before anything is built. numpy numbers are accepted and stored as Python numbers.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from ost_env.config_checks import (
    MAX_LATENCY,
    MAX_OBJECTS,
    MAX_REWARD,
    MAX_ROBOTS,
    MAX_TICKS,
    check_int,
    check_real_field,
    check_room,
    normalise_numbers,
    object_specs,
    resolve_counts,
)
from ost_env.world.generator import ObjectSpec
from ost_env.world.params import PhysicsParams

RENDER_MODES = ("human", "rgb_array")
PRIORITY_RULES = ("index", "object-size", "discovery-time")
MODULES = ("search", "motion", "cooperation")
"""The functional modules whose decisions a policy can take instead of the script."""
STEP_MODES = ("tick", "decision")
ILLEGAL_ACTIONS = ("raise", "noop")
MAX_DECISION_OPTIONS = 8

LearnedModules = tuple[tuple[str, tuple[int, ...]], ...]
# n_objects and n_max hold None until __post_init__ fills them, so that a value given together
# with ``objects`` can be told from the default; once built they are always ints.
_NOT_GIVEN: Any = None


@dataclass(frozen=True, kw_only=True)
class OSTConfig:
    """Every setting of an Object-Sorting Task episode. Defaults are ours: the paper gives none."""

    n_robots: int = 4
    """N: robots, one per subarea; 1..1024, each subarea at least a robot diameter across."""
    n_objects: int = _NOT_GIVEN
    """M: objects placed at random, 0..1024; default 8. With ``objects`` it is their number
    (leave it out, or give that number)."""
    n_max: int = _NOT_GIVEN
    """Each random object needs n_i robots, n_i uniform in 1..n_max; 1..1024, default 3. With
    ``objects`` it is their largest n_required (leave it out, or give that number)."""
    objects: tuple[ObjectSpec, ...] | None = None
    """An explicit scene instead of random objects, at most 1024: per object an ObjectSpec, a
    (location, destination, n) triple or a dict with keys location, destination, n_required;
    every object inside the area, none overlapping another."""
    depots: bool = False
    """Random objects that need the same n share one destination (the "sorting" reading); not
    with ``objects``, whose specs hold their own destinations."""
    allow_unsolvable: bool = False
    """Allow N < n_max (or an object needing more than N robots): an instance that cannot end."""
    script: str = "hcp"
    """The protocol script every robot runs: a shipped name (hcp, hcp-literal,
    hcp-no-deadlock-handling) or a path to a .ost file."""
    max_cycles: int = 10_000
    """Ticks before the episode is truncated; 1..10**9."""
    render_mode: str | None = None
    """None, "human" or "rgb_array"."""
    # -- physics ---------------------------------------------------------------------------
    area_width: float = 20.0
    """Area width (m), 1..1000."""
    area_height: float = 20.0
    """Area height (m), 1..1000."""
    speed: float = 1.0
    """Top speed of a free robot (m/s), 0.01..1000 and below robot_radius * 4 / dt (a robot
    moves less than its radius per physics substep)."""
    carry_speed: float = 0.5
    """Speed of a carried object and its group (m/s), 0.01..speed."""
    sensing_radius: float = 1.5
    """Object recognition range (m), 3 * robot_radius..1000."""
    dt: float = 0.1
    """Seconds per tick, 0.001..10."""
    robot_radius: float = 0.25
    """Robot radius (m), 0.05..5 and below half the smaller area side."""
    # -- protocol --------------------------------------------------------------------------
    latency: int = 1
    """Ticks between sending a message and its delivery, 1..10**6."""
    wait_timeout: int | None = None
    """Ticks in WAITING before C-wait-timeout; must exceed the message round trip 2 x latency
    (the answers to a help request arrive before the wait can time out), at most 10**9.
    None: 1.5 x the time to cross the diagonal at carrying speed, and at least 2 x latency + 1."""
    blocked_timeout: int | None = None
    """Ticks in BLOCKED before C-blocked-timeout (then again each time it elapses); must exceed
    the message round trip 2 x latency, at most 10**9. None: 2 x latency + 10."""
    priority: str = "index"
    """The total order of deadlock resolution: index, object-size or discovery-time."""
    # -- rewards and recording -------------------------------------------------------------
    delivery_reward: float = 1.0
    """Team reward per delivered object, -1e6..1e6."""
    tick_cost: float = 0.001
    """Team cost per tick, -1e6..1e6."""
    record_trace: bool = False
    """Keep every fired rule and every message, for :meth:`trace`."""
    record_in_infos: bool = False
    """Also put the episode record (nested, with strings) into every robot's infos of the last
    step, under ``"ost_episode"``. Off by default: clients that build tensor specs from the
    infos (TorchRL, Tianshou) need the same numeric keys on every step. The record is always
    available as ``env.episode_record()``."""
    # -- learned modules -------------------------------------------------------------------
    learned_modules: Any = ()
    """Modules whose decisions are the robots' actions instead of the script's: a sequence of
    module names (``("cooperation",)``: for every robot) or a mapping module -> robot indices
    (``{"cooperation": [0]}``). Modules: search (the next cell of the own subarea to sweep),
    motion (the velocity command), cooperation (M-offer-help, M-select-partner, M-resolution).
    Stored normalised as ((module, robots), ...) in module order."""
    step_mode: str = "tick"
    """"tick": one step per tick (a step that answers a decision raised mid-tick finishes that
    tick); "decision": scripted ticks run until some learned module has a decision pending or
    the episode ends, rewards summed over the ticks run."""
    decision_options: int = 4
    """K: the options of a cooperation decision a policy sees and may choose (the K best by the
    rule's own ranking), 1..8; at least n_max - 1 when cooperation is learned."""
    illegal_action: str = "raise"
    """An action outside the mask: "raise" (ValueError, nothing changes) or "noop" (the robot
    falls back to the script: the no-op, or the scripted choice of its pending decision)."""
    extra: Mapping[str, Any] = field(default_factory=dict, repr=False)
    """Reserved; must be empty."""

    def __post_init__(self) -> None:
        normalise_numbers(self)
        check_int(self, "n_robots", 1, MAX_ROBOTS)
        check_int(self, "max_cycles", 1, MAX_TICKS)
        check_int(self, "latency", 1, MAX_LATENCY)
        if self.objects is not None:
            object.__setattr__(self, "objects", object_specs(self.objects))
        resolve_counts(self)
        check_int(self, "n_objects", 0, MAX_OBJECTS)
        check_int(self, "n_max", 1, MAX_ROBOTS)
        for name in ("depots", "allow_unsolvable", "record_trace", "record_in_infos"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if not isinstance(self.script, str) or not self.script:
            raise ValueError(f"script must be a shipped script name or a path, got {self.script!r}")
        if self.render_mode is not None and self.render_mode not in RENDER_MODES:
            raise ValueError(
                f"render_mode must be None or one of {RENDER_MODES}, got {self.render_mode!r}"
            )
        if self.priority not in PRIORITY_RULES:
            raise ValueError(f"priority must be one of {PRIORITY_RULES}, got {self.priority!r}")
        for name in ("delivery_reward", "tick_cost"):
            check_real_field(self, name, -MAX_REWARD, MAX_REWARD)
        if self.extra:
            raise ValueError(f"extra must be empty, got {dict(self.extra)!r}")
        object.__setattr__(self, "learned_modules", _learned(self.learned_modules, self.n_robots))
        if self.step_mode not in STEP_MODES:
            raise ValueError(f"step_mode must be one of {STEP_MODES}, got {self.step_mode!r}")
        if self.illegal_action not in ILLEGAL_ACTIONS:
            raise ValueError(
                f"illegal_action must be one of {ILLEGAL_ACTIONS}, got {self.illegal_action!r}"
            )
        k = self.decision_options
        if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= MAX_DECISION_OPTIONS:
            raise ValueError(
                f"decision_options must be an int in 1..{MAX_DECISION_OPTIONS}, got {k!r}"
            )
        physics = self.physics  # validates the physical settings now, naming the field
        check_room(self, physics)
        if self.objects is not None:
            _check_scene(self.objects, physics)
        for name in ("wait_timeout", "blocked_timeout"):
            value = getattr(self, name)
            if value is None:
                continue
            check_int(self, name, 1, MAX_TICKS)
            if value <= 2 * self.latency:
                raise ValueError(
                    f"{name} must exceed the message round trip 2 x latency = "
                    f"{2 * self.latency} ticks, got {value}"
                )
        needed = self.largest_n
        if self.learned.get("cooperation") and self.decision_options < needed - 1:
            raise ValueError(
                f"decision_options must be at least n_max - 1 = {needed - 1} when cooperation "
                f"is learned (a requester may need that many partners at once), got "
                f"{self.decision_options}"
            )
        if needed > self.n_robots and not self.allow_unsolvable:
            raise ValueError(
                f"n_robots must be >= the {needed} robots the largest object needs "
                f"(n_max or an explicit object), got {self.n_robots}: the task cannot be "
                f"completed; pass allow_unsolvable=True to build it anyway"
            )

    @property
    def learned(self) -> dict[str, frozenset[int]]:
        """Module -> the robots whose decisions of that module are actions."""
        return {m: frozenset(r) for m, r in self.learned_modules}

    @property
    def largest_n(self) -> int:
        if self.objects is not None:
            return max((o.n_required for o in self.objects), default=0)
        return self.n_max if self.n_objects > 0 else 0

    @property
    def physics(self) -> PhysicsParams:
        return PhysicsParams(
            area_width=self.area_width,
            area_height=self.area_height,
            speed=self.speed,
            carry_speed=self.carry_speed,
            sensing_radius=self.sensing_radius,
            dt=self.dt,
            robot_radius=self.robot_radius,
        )

    @property
    def wait_timeout_ticks(self) -> int:
        if self.wait_timeout is not None:
            return self.wait_timeout
        seconds = 1.5 * self.physics.diagonal / self.carry_speed
        return max(math.ceil(seconds / self.dt), 2 * self.latency + 1)

    @property
    def blocked_timeout_ticks(self) -> int:
        return self.blocked_timeout if self.blocked_timeout is not None else 2 * self.latency + 10

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> OSTConfig:
        """Build from a mapping; unknown keys raise ValueError listing the valid ones."""
        valid = [f.name for f in fields(cls) if f.name != "extra"]
        unknown = sorted(set(values) - set(valid))
        if unknown:
            raise ValueError(f"unknown config keys {unknown}; valid keys: {', '.join(valid)}")
        return cls(**dict(values))

    def to_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out.pop("extra")
        out["learned_modules"] = {m: list(r) for m, r in self.learned_modules}
        if self.objects is not None:
            out["objects"] = [
                [list(o.location), list(o.destination), o.n_required] for o in self.objects
            ]
        return out

    def digest(self) -> str:
        """A stable sha256 of every setting that can change an episode (all but the render mode
        and ``record_in_infos``), for sweep records."""
        values = self.to_dict()
        values.pop("render_mode")
        values.pop("record_in_infos")
        return hashlib.sha256(json.dumps(values, sort_keys=True).encode()).hexdigest()


def _learned(value: object, n_robots: int) -> LearnedModules:
    """Normalise ``learned_modules`` to ((module, sorted robots), ...) in MODULES order."""
    every = tuple(range(n_robots))
    chosen: dict[str, tuple[int, ...]] = {}
    if isinstance(value, Mapping):
        items = list(value.items())
    elif isinstance(value, str) or not isinstance(value, Sequence):
        raise ValueError(
            f"learned_modules must be a sequence of module names or a mapping module -> robot "
            f"indices, got {value!r}; modules: {', '.join(MODULES)}"
        )
    else:
        items = []
        for item in value:
            if isinstance(item, tuple | list) and len(item) == 2 and isinstance(item[0], str):
                items.append((item[0], item[1]))
            else:
                items.append((item, every))
    for module, robots in items:
        if module not in MODULES:
            raise ValueError(
                f"learned_modules: unknown module {module!r}; modules: {', '.join(MODULES)}"
            )
        if module in chosen:
            raise ValueError(f"learned_modules names {module!r} twice")
        if isinstance(robots, str) or not isinstance(robots, Sequence | set | frozenset):
            raise ValueError(
                f"learned_modules[{module!r}] must be a sequence of robot indices, got {robots!r}"
            )
        picked = []
        for r in robots:
            if isinstance(r, bool) or not isinstance(r, int | np.integer) or not 0 <= r < n_robots:
                raise ValueError(
                    f"learned_modules[{module!r}]: robot {r!r} out of range; robots are "
                    f"0..{n_robots - 1}"
                )
            picked.append(int(r))
        if len(set(picked)) != len(picked):
            raise ValueError(f"learned_modules[{module!r}] names a robot twice: {picked}")
        if picked:
            chosen[module] = tuple(sorted(picked))
    return tuple((m, chosen[m]) for m in MODULES if m in chosen)


def _check_scene(objects: tuple[ObjectSpec, ...], p: PhysicsParams) -> None:
    """Every object and destination inside the area, no two objects overlapping."""
    w, h = p.area_width, p.area_height
    for i, o in enumerate(objects):
        r = p.object_radius(int(o.n_required))
        for name, (x, y) in (("location", o.location), ("destination", o.destination)):
            if not (r <= x <= w - r and r <= y <= h - r):
                raise ValueError(
                    f"objects[{i}].{name} {(x, y)} must lie in [{r:g}, {w - r:g}] x "
                    f"[{r:g}, {h - r:g}] (inside the area, radius {r:g} from its walls)"
                )
        if math.dist(o.location, o.destination) <= p.delivery_tolerance:
            raise ValueError(
                f"objects[{i}] lies within the delivery tolerance "
                f"({p.delivery_tolerance} m) of its destination; move one of them"
            )
        for k in range(i):
            other = objects[k]
            gap = math.dist(o.location, other.location) - r - p.object_radius(int(other.n_required))
            if gap < 0:
                raise ValueError(
                    f"objects[{i}] at {o.location} overlaps objects[{k}] at {other.location}"
                )
