"""The checks behind :class:`ost_env.config.OSTConfig`: numbers, sizes, scenes, defaults.

Kept apart from the dataclass so that fields added to it keep their own checks beside these.
Every check raises ValueError naming the field, the value given and what is valid, before the
env exists. The size limits keep construction, ``reset()`` and a step bounded in time and memory
(a reset at the limits takes seconds, not hours, and no array outgrows memory); they are far above
the shipped benchmarks (N up to 256, M = 2N).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ost_env.world.cells import MAX_CELLS, REACHED, cell_shape
from ost_env.world.generator import ObjectSpec
from ost_env.world.layout import grid_shape
from ost_env.world.params import PhysicsParams

__all__ = [
    "DEFAULT_N_MAX",
    "DEFAULT_N_OBJECTS",
    "MAX_LATENCY",
    "MAX_OBJECTS",
    "MAX_REWARD",
    "MAX_ROBOTS",
    "MAX_TICKS",
    "OBJECT_SPEC",
    "check_int",
    "check_room",
    "normalise_numbers",
    "object_specs",
    "resolve_counts",
]

MAX_ROBOTS = 1024
"""Largest n_robots (and n_max, and n_required of an explicit object)."""
MAX_OBJECTS = 1024
"""Largest n_objects, and the most objects an explicit scene may hold."""
MAX_TICKS = 10**9
"""Largest max_cycles, wait_timeout and blocked_timeout (ticks)."""
MAX_LATENCY = 10**6
"""Largest latency (ticks)."""
MAX_REWARD = 1e6
"""Largest magnitude of delivery_reward and tick_cost, so returns stay finite."""
DEFAULT_N_OBJECTS = 8
"""n_objects when neither it nor ``objects`` is given."""
DEFAULT_N_MAX = 3
"""n_max when neither it nor ``objects`` is given."""

OBJECT_SPEC = (
    "an object spec is ObjectSpec(location=(x, y), destination=(x, y), n_required=n), a "
    "(location, destination, n) triple, or a dict with exactly the keys location, destination "
    f"and n_required; n is an int in [1, {MAX_ROBOTS}]"
)

_INT_FIELDS = (
    "n_robots",
    "n_objects",
    "n_max",
    "max_cycles",
    "latency",
    "wait_timeout",
    "blocked_timeout",
    "decision_options",
)
_FLOAT_FIELDS = (
    "area_width",
    "area_height",
    "speed",
    "carry_speed",
    "sensing_radius",
    "dt",
    "robot_radius",
    "delivery_reward",
    "tick_cost",
)
_BOOL_FIELDS = ("depots", "allow_unsolvable", "record_trace", "record_in_infos")
_REAL = (int, float, np.integer, np.floating)


def _is_real(value: object) -> bool:
    return isinstance(value, _REAL) and not isinstance(value, bool | np.bool_)


def normalise_numbers(config: Any) -> None:
    """Store numpy numbers (and ints in float fields) as Python int / float / bool.

    The record, the digest and JSON need plain Python values; a value of the wrong kind is left
    as it is, for its own check to reject with the field's name.
    """
    for name in _INT_FIELDS:
        value = getattr(config, name)
        if isinstance(value, np.integer):
            object.__setattr__(config, name, int(value))
    for name in _FLOAT_FIELDS:
        value = getattr(config, name)
        if _is_real(value):
            # An int beyond the float range stays as it is: its range check says so.
            with contextlib.suppress(OverflowError):
                object.__setattr__(config, name, float(value))
    for name in _BOOL_FIELDS:
        value = getattr(config, name)
        if isinstance(value, np.bool_):
            object.__setattr__(config, name, bool(value))


def check_int(config: Any, name: str, low: int, high: int) -> None:
    value = getattr(config, name)
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValueError(f"{name} must be an int >= {low} and <= {high}, got {value!r}")


def check_real_field(config: Any, name: str, low: float, high: float) -> None:
    value = getattr(config, name)
    if not (_is_real(value) and isinstance(value, float) and low <= value <= high):
        raise ValueError(f"{name} must be a finite number in [{low:g}, {high:g}], got {value!r}")


def resolve_counts(config: Any) -> None:
    """Fill n_objects and n_max when not given (None), and refuse them if they contradict objects.

    With an explicit scene n_objects is its length and n_max its largest n_required (1 for an
    empty scene); given as well, they must agree with it, so that ``replace`` and
    ``from_dict(to_dict())`` rebuild the same config while a contradiction is an error.
    """
    if config.objects is None:
        if config.n_objects is None:
            object.__setattr__(config, "n_objects", DEFAULT_N_OBJECTS)
        if config.n_max is None:
            object.__setattr__(config, "n_max", DEFAULT_N_MAX)
        return
    if config.depots is True:  # a non-bool is refused later, as for every flag
        raise ValueError(
            "depots=True contradicts objects: depots place the destinations of random objects, "
            "and an explicit scene gives each object its own; leave depots out with objects"
        )
    count = len(config.objects)
    largest = max((o.n_required for o in config.objects), default=0)
    for name, implied, what in (
        ("n_objects", count, f"holds {count} objects"),
        (
            "n_max",
            max(largest, 1),
            f"needs at most {largest} robots per object" if count else "holds no objects",
        ),
    ):
        given = getattr(config, name)
        if given is None:
            object.__setattr__(config, name, implied)
        elif given != implied or isinstance(given, bool):
            raise ValueError(
                f"{name}={given!r} contradicts objects, which {what}: leave {name} out "
                f"(or None) with an explicit scene, as it is taken from objects, or make it "
                f"{implied}"
            )


def object_specs(objects: object) -> tuple[ObjectSpec, ...]:
    """The scene as ObjectSpecs of Python floats and ints, or ValueError saying what a spec is."""
    if isinstance(objects, str | bytes | Mapping) or not isinstance(objects, Sequence):
        raise ValueError(
            f"objects must be a sequence of object specs ({OBJECT_SPEC}), got {objects!r}"
        )
    if len(objects) > MAX_OBJECTS:
        raise ValueError(f"objects must hold at most {MAX_OBJECTS} objects, got {len(objects)}")
    return tuple(_spec(item, i) for i, item in enumerate(objects))


def _spec(item: object, index: int) -> ObjectSpec:
    if isinstance(item, ObjectSpec):
        parts: tuple[object, object, object] = (item.location, item.destination, item.n_required)
    elif isinstance(item, Mapping):
        keys = {"location", "destination", "n_required"}
        if set(item) != keys:
            raise ValueError(
                f"objects[{index}] has the keys {sorted(item, key=repr)}, expected exactly "
                f"{sorted(keys)}; {OBJECT_SPEC}"
            )
        parts = (item["location"], item["destination"], item["n_required"])
    elif isinstance(item, Sequence) and not isinstance(item, str | bytes) and len(item) == 3:
        parts = (item[0], item[1], item[2])
    else:
        raise ValueError(f"objects[{index}] is not an object spec, got {item!r}; {OBJECT_SPEC}")
    location = _point(parts[0], index, "location")
    destination = _point(parts[1], index, "destination")
    n = parts[2]
    if isinstance(n, bool | np.bool_) or not isinstance(n, int | np.integer):
        raise ValueError(f"objects[{index}].n_required must be an int, got {n!r}; {OBJECT_SPEC}")
    if not 1 <= n <= MAX_ROBOTS:
        raise ValueError(
            f"objects[{index}].n_required must be >= 1 and <= {MAX_ROBOTS}, got {n!r}; "
            f"{OBJECT_SPEC}"
        )
    return ObjectSpec(location, destination, int(n))


def _point(value: object, index: int, name: str) -> tuple[float, float]:
    if (
        isinstance(value, str | bytes)
        or not isinstance(value, Sequence | np.ndarray)
        or len(value) != 2
        or not all(_is_real(v) for v in value)
    ):
        raise ValueError(
            f"objects[{index}].{name} must be two finite coordinates (x, y) in metres, got "
            f"{value!r}; {OBJECT_SPEC}"
        )
    try:
        x, y = float(value[0]), float(value[1])
    except OverflowError:
        x = y = math.inf
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(
            f"objects[{index}].{name} must be two finite coordinates (x, y) in metres, got "
            f"{value!r}; {OBJECT_SPEC}"
        )
    return x, y


def check_room(config: Any, p: PhysicsParams) -> None:
    """Each robot fits in its own subarea, the coverage cells are not too many, and the random
    objects fit in the area."""
    w, h, rr = p.area_width, p.area_height, p.robot_radius
    rows, cols = grid_shape(config.n_robots, w, h)
    cell_w, cell_h = w / cols, h / rows
    if min(cell_w, cell_h) < 2 * rr * (1 - 1e-9):  # a side divided exactly may round down
        raise ValueError(
            f"n_robots={config.n_robots} splits the {w:g} x {h:g} m area into {rows} x {cols} "
            f"subareas of {cell_w:g} x {cell_h:g} m, each of which must hold a robot (be at "
            f"least 2 * robot_radius = {2 * rr:g} m across): fewer robots, smaller robots or a "
            f"larger area"
        )
    try:
        rows_c, cols_c = cell_shape(cell_w, cell_h, p.sensing_radius, REACHED)
        about = ""
    except ValueError:  # over MAX_CELLS in one subarea: estimate as cell_shape does
        side = math.sqrt(2.0) * (p.sensing_radius - REACHED)
        rows_c, cols_c = math.ceil(cell_h / side), math.ceil(cell_w / side)
        about = "about "
    cells = config.n_robots * rows_c * cols_c
    if cells > MAX_CELLS:
        raise ValueError(
            f"sensing_radius={p.sensing_radius:g} cuts the {w:g} x {h:g} m area into {about}"
            f"{cells} coverage cells (each at most 2 * (sensing_radius - {REACHED:g}) m across), "
            f"more than {MAX_CELLS}: a larger sensing_radius or a smaller area"
        )
    if config.objects is None:
        # The generator's rule (checked there too, whatever n_objects): the largest random
        # object, kept two robot radii from the walls, must fit between them.
        span = 2 * (p.object_radius(config.n_max) + 2 * rr)
        if span >= min(w, h):
            raise ValueError(
                f"n_max={config.n_max} makes random objects too large for a {w:g} x {h:g} m "
                f"area: one needing n_max robots spans {span:g} m with its wall clearance, which "
                f"must be < the smaller side; a smaller n_max or a larger area"
            )
    if config.objects is None and config.n_objects:
        # Random objects keep r_i + r_j + 4 robot radii between centres: discs of radius
        # r + 2 * robot_radius around them are disjoint and inside the area, so their total
        # area bounds how many can exist. A necessary bound only: reset() may still find a
        # dense scene too crowded to sample.
        reach = p.object_radius(1) + 2 * rr
        most = math.floor(w * h / (math.pi * reach * reach))
        if config.n_objects > most:
            raise ValueError(
                f"n_objects={config.n_objects} cannot fit in a {w:g} x {h:g} m area: each object "
                f"keeps a disc of radius >= {reach:g} m clear, so at most {most} fit; fewer "
                f"objects or a larger area"
            )
