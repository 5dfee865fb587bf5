"""Configs cannot crash the env: ranges, numpy numbers, size limits, scene contradictions.

Each repro of issue 8 ("inputs that crash it") and of issue 9's config papercuts has a test here
that failed before the ranges existed. The property test draws config dicts mixing valid,
boundary and invalid values, numpy scalars and wrong types: each either builds, resets and runs
a few steps with the world's invariants holding on every tick, or raises ValueError naming a
field and what is valid. Dicts drawn only from the "safe" values (every combination of which is
valid by construction) must build and run: the checks are not stricter than their ranges.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import time
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ost_env import OSTConfig, ost_v0
from ost_env.config_checks import MAX_OBJECTS, MAX_ROBOTS
from ost_env.world.generator import ObjectSpec
from ost_env.world.params import RANGES, PhysicsParams

FLOAT_FIELDS = ("area_width", "area_height", "speed", "carry_speed", "sensing_radius", "dt",
                "robot_radius", "delivery_reward", "tick_cost")  # fmt: skip
INT_FIELDS = ("n_robots", "n_objects", "n_max", "max_cycles", "latency", "wait_timeout",
              "blocked_timeout")  # fmt: skip
FIELD_NAMES = [f.name for f in dataclasses.fields(OSTConfig)]


def config_error(**config: Any) -> str:
    with pytest.raises(ValueError) as info:
        OSTConfig(**config)
    return str(info.value)


def run(env: Any, steps: int, seed: int = 0) -> None:
    """Reset and step, checking the world's invariants after every tick."""
    env.reset(seed=seed)
    for tick in range(1, steps + 1):
        if not env.agents:
            break
        observations, rewards, *_ = env.step({a: 0 for a in env.agents})
        assert env.tick == tick
        world = env.world
        assert (
            np.isfinite(world.robot_positions).all() and np.isfinite(world.robot_velocities).all()
        )
        assert world.all_inside(), (world.robot_positions, world.object_positions)
        for agent, obs in observations.items():
            assert env.observation_space(agent).contains(obs), agent
        assert all(type(r) is float and math.isfinite(r) for r in rewards.values())
    json.dumps(env.episode_record())


# -- the repros of issue 8 -----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("config", "field", "bound"),
    [({"dt": 100}, "dt", "10"), ({"speed": 1e6}, "speed", "1000"),
     ({"area_width": 1e300, "area_height": 1e300}, "area_width", "1000"),
     ({"area_height": 1e300}, "area_height", "1000"),
     ({"robot_radius": 1e-300}, "robot_radius", "0.05"),
     ({"dt": 10**400}, "dt", "10"), ({"carry_speed": math.nan}, "carry_speed", "0.01")],
)  # fmt: skip
def test_out_of_range_physics_names_the_field_and_range(
    config: dict[str, Any], field: str, bound: str
) -> None:
    message = config_error(**config)
    assert field in message and bound in message, message


@pytest.mark.parametrize("dt", [2.0, 1.0, 0.5])
def test_a_robot_moves_less_than_its_radius_per_substep(dt: float) -> None:
    """At the limit speed * dt / substeps == robot_radius it is refused; just below, it runs and
    no robot leaves the area (dt=100 and speed=1e6 used to put robots outside on tick 1)."""
    limit = 0.25 * 4 / dt
    message = config_error(dt=dt, speed=limit, carry_speed=0.1)
    assert "speed must be <" in message and f"{limit:g}" in message
    speed = math.nextafter(limit, 0.0)
    run(ost_v0.parallel_env(dt=dt, speed=speed, carry_speed=speed / 2, max_cycles=60), 60)


def test_numpy_numbers_are_accepted_and_normalised() -> None:
    """dt=np.int64(4) used to build, then fail building the record on the last step."""
    env = ost_v0.parallel_env(
        n_robots=np.int64(4), n_objects=np.int32(3), n_max=np.uint8(2), max_cycles=np.int64(5),
        dt=np.int64(1), speed=np.float32(0.5), carry_speed=np.float16(0.25),
        area_width=np.int16(20), area_height=np.float64(20.0), sensing_radius=np.float32(1.5),
        robot_radius=np.float32(0.25), latency=np.int8(1), wait_timeout=np.int64(50),
        blocked_timeout=np.uint16(12), delivery_reward=np.float32(2.0), tick_cost=np.int64(0),
        depots=np.bool_(False), record_trace=np.bool_(True),
    )  # fmt: skip
    cfg = env.config
    for name in INT_FIELDS:
        assert type(getattr(cfg, name)) is int, name
    for name in FLOAT_FIELDS:
        assert type(getattr(cfg, name)) is float, name
    assert type(cfg.depots) is bool and type(cfg.record_trace) is bool
    assert cfg.speed == float(np.float32(0.5)) and cfg.dt == 1.0
    env.reset(seed=np.int64(3))
    assert type(env.seed_used) is int
    while env.agents:
        env.step({a: 0 for a in env.agents})
    assert env.tick == 5 and env.episode_record()["ticks"] == 5
    json.dumps(env.episode_record())
    plain = OSTConfig(**{**cfg.to_dict(), "objects": None})
    assert plain.digest() == cfg.digest() and json.dumps(cfg.to_dict())


def test_ints_in_float_fields_give_the_digest_of_floats() -> None:
    assert OSTConfig(area_width=20, dt=np.int64(1), speed=0.5, tick_cost=0).digest() == (
        OSTConfig(area_width=20.0, dt=1.0, speed=0.5, tick_cost=0.0).digest()
    )


GRID_SCENE = [((10.0 + 10 * (k % 32), 10.0 + 10 * (k // 32)), (15.0, 5.0), 1)
              for k in range(MAX_OBJECTS + 1)]  # fmt: skip
"""One object too many, none overlapping: the old checks accepted it."""


@pytest.mark.parametrize(
    ("config", "field"),
    [({"n_robots": 10**6}, "n_robots"), ({"n_robots": 10**400}, "n_robots"),
     ({"n_robots": MAX_ROBOTS + 1, "area_width": 1000.0, "area_height": 1000.0}, "n_robots"),
     ({"n_objects": 10**9}, "n_objects"), ({"n_objects": MAX_OBJECTS + 1}, "n_objects"),
     ({"n_max": 10**300, "allow_unsolvable": True}, "n_max"),
     ({"max_cycles": 10**10}, "max_cycles"),
     ({"latency": 10**12}, "latency"), ({"wait_timeout": 10**12}, "wait_timeout"),
     ({"area_width": 1e6, "area_height": 1e6}, "area_width"),
     ({"objects": GRID_SCENE, "area_width": 1000.0, "area_height": 1000.0}, "objects"),
     ({"objects": [((5.0, 5.0), (9.0, 9.0), 10**400)], "allow_unsolvable": True}, "n_required"),
     ({"objects": [((10**400, 5.0), (9.0, 9.0), 1)]}, "location")],
)  # fmt: skip
def test_huge_sizes_are_refused_at_once(config: dict[str, Any], field: str) -> None:
    """A huge n_robots or area used to hang in reset() or raise MemoryError / OverflowError."""
    start = time.perf_counter()
    message = config_error(**config)
    assert time.perf_counter() - start < 1.0
    assert field in message and re.search(r"<=|\[|at most", message), message


def test_each_robot_needs_room_in_its_subarea() -> None:
    message = config_error(n_robots=1024, area_width=10.0, area_height=10.0, n_objects=0)
    assert "n_robots" in message and "32 x 32" in message and "robot_radius" in message
    OSTConfig(n_robots=1024, area_width=16.0, area_height=16.0, n_objects=0)  # 0.5 m cells fit


def test_random_objects_that_cannot_fit_are_refused_by_the_config() -> None:
    message = config_error(n_objects=MAX_OBJECTS)
    assert "n_objects" in message and "at most" in message
    env = ost_v0.parallel_env(n_objects=150)  # below the bound: reset may still find it crowded
    with pytest.raises(ValueError, match="crowded"):
        env.reset(seed=0)


def test_random_objects_too_large_for_the_area_are_refused_by_the_config() -> None:
    """reset() used to find it, naming no field of the config, even with n_objects=0."""
    message = config_error(area_width=1.0, area_height=1.0, n_robots=1, n_objects=0)
    assert "n_max=3" in message and "too large" in message
    OSTConfig(area_width=1.0, area_height=1.0, n_robots=1, objects=())  # no random objects


def test_sensing_radius_keeps_sweep_lanes_off_the_walls() -> None:
    """Just above the old bound (2 * robot_radius) the sweep needed ~1e4 lanes per subarea and
    put home points inside a wall."""
    message = config_error(sensing_radius=0.5000001)
    assert "sensing_radius" in message and "0.75" in message
    run(ost_v0.parallel_env(sensing_radius=0.75, max_cycles=20), 20)


def test_too_many_coverage_cells_are_refused_by_the_config() -> None:
    """reset() found it (naming no field) once the subarea's cells were counted."""
    start = time.perf_counter()
    message = config_error(area_width=1000.0, area_height=1000.0, sensing_radius=0.4,
                           robot_radius=0.1)  # fmt: skip
    assert time.perf_counter() - start < 1.0
    assert "sensing_radius" in message and "coverage cells" in message
    OSTConfig(area_width=1000.0, area_height=1000.0, sensing_radius=1.5)


def test_derived_timeouts_stay_finite_at_the_extremes() -> None:
    cfg = OSTConfig(area_width=1000.0, area_height=1000.0, speed=0.01, carry_speed=0.01,
                    dt=0.001, n_objects=0)  # fmt: skip
    assert type(cfg.wait_timeout_ticks) is int and 0 < cfg.wait_timeout_ticks < 10**9


def test_physics_ranges_are_enforced_by_physics_params() -> None:
    for name, (low, high) in RANGES.items():
        if name == "substeps":
            continue
        for bad in (low - (abs(low) or 1.0) * 1e-6, high * (1 + 1e-9), math.nan, math.inf):
            with pytest.raises(ValueError, match=name):
                PhysicsParams(**{name: bad})
    assert type(PhysicsParams(substeps=np.int64(4)).substeps) is int
    with pytest.raises(ValueError, match="substeps"):
        PhysicsParams(substeps=101)


# -- issue 9: contradictory arguments and object specs -------------------------------------------
SCENE = [((5.0, 5.0), (12.0, 12.0), 2), ((15.0, 5.0), (5.0, 15.0), 1)]


@pytest.mark.parametrize(
    ("given", "word"),
    [({"n_objects": 5}, "n_objects"), ({"n_objects": 0}, "n_objects"), ({"n_max": 3}, "n_max"),
     ({"n_max": 1}, "n_max")],
)  # fmt: skip
def test_counts_that_contradict_the_scene_are_errors(given: dict[str, int], word: str) -> None:
    """n_objects was silently ignored when objects was given."""
    message = config_error(n_robots=2, objects=SCENE, **given)
    assert word in message and "contradicts objects" in message


def test_counts_that_agree_with_the_scene_and_round_trips() -> None:
    cfg = OSTConfig(n_robots=2, objects=SCENE)
    assert (cfg.n_objects, cfg.n_max) == (2, 2)
    assert OSTConfig(n_robots=2, objects=SCENE, n_objects=2, n_max=2) == cfg
    assert dataclasses.replace(cfg, max_cycles=5).objects == cfg.objects
    assert OSTConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="n_objects"):
        dataclasses.replace(cfg, objects=SCENE[:1])  # the count now contradicts the new scene
    default = OSTConfig()
    assert (default.n_objects, default.n_max) == (8, 3)
    assert OSTConfig.from_dict(default.to_dict()) == default
    assert OSTConfig(objects=()).n_objects == 0


def test_dict_object_specs() -> None:
    """A dict spec used to leak "too many values to unpack (expected 2)"."""
    spec = {"location": (5, 5), "destination": np.array([12.0, 12.0]), "n_required": np.int64(2)}
    cfg = OSTConfig(n_robots=2, objects=[spec])
    assert cfg.objects == (ObjectSpec((5.0, 5.0), (12.0, 12.0), 2),)
    assert type(cfg.objects[0].n_required) is int
    json.dumps(cfg.to_dict())
    bad_specs = (
        {"location": (5, 5), "destination": (9, 9)},
        {"loc": (5, 5), "destination": (9, 9), "n_required": 1},
        {"location": "ab", "destination": (9, 9), "n_required": 1},
    )
    for bad in bad_specs:
        message = config_error(n_robots=2, objects=[bad])
        assert "objects[0]" in message and "an object spec is" in message
        assert "unpack" not in message
    assert "an object spec is" in config_error(objects={"location": (5, 5)})


# -- property: every config dict either runs or names its fault ---------------------------------
SAFE: dict[str, st.SearchStrategy[Any]] = {
    "n_robots": st.integers(3, 6), "n_objects": st.integers(0, 5), "n_max": st.integers(1, 3),
    "max_cycles": st.integers(1, 50), "latency": st.integers(1, 3),
    "wait_timeout": st.none() | st.integers(7, 500),
    "blocked_timeout": st.none() | st.integers(7, 40),
    "area_width": st.floats(10.0, 40.0), "area_height": st.floats(10.0, 40.0),
    "speed": st.floats(0.5, 2.0), "carry_speed": st.floats(0.2, 0.5), "dt": st.floats(0.02, 0.1),
    "sensing_radius": st.floats(1.0, 2.0), "robot_radius": st.floats(0.1, 0.3),
    "delivery_reward": st.floats(-10.0, 10.0), "tick_cost": st.floats(-10.0, 10.0),
    "priority": st.sampled_from(["index", "object-size", "discovery-time"]),
    "script": st.sampled_from(["hcp", "hcp-literal", "hcp-no-deadlock-handling"]),
    "depots": st.booleans(), "record_trace": st.booleans(), "allow_unsolvable": st.booleans(),
}  # fmt: skip
JUNK = st.sampled_from([None, "1", "", [1], (2.0,), {"a": 1}, 1j, True, False, np.bool_(True),
                        object()])  # fmt: skip


def _number_forms(value: float) -> st.SearchStrategy[Any]:
    """``value`` as Python and numpy numbers of several widths."""
    with np.errstate(over="ignore"):  # a float32 of 1e300 is inf: a fine value to try too
        forms: list[Any] = [value, np.float64(value), np.float32(value)]
    if float(value).is_integer() and abs(value) < 2**31:
        forms += [int(value), np.int64(int(value)), np.int32(int(value))]
    return st.sampled_from(forms)


def _risky_float(name: str, low: float, high: float) -> st.SearchStrategy[Any]:
    edges = [low, high, math.nextafter(low, -math.inf), math.nextafter(high, math.inf), 0.0,
             -low, 2 * high, 1e300, -1e300, math.nan, math.inf, -math.inf, 10**400]  # fmt: skip
    return st.sampled_from(edges).flatmap(
        lambda v: _number_forms(v) if isinstance(v, float) else st.just(v)
    ) | st.floats(low, high).flatmap(_number_forms)


def _risky_int(low: int, high: int, valid_high: int) -> st.SearchStrategy[Any]:
    """Boundary and invalid ints, and valid ones up to ``valid_high``."""
    edges = [low, low - 1, high + 1, -1, 10**12, 10**400, 2.0, 2.5, math.nan]
    return (st.sampled_from(edges) | st.integers(low, valid_high)).flatmap(
        lambda v: _number_forms(float(v)) if isinstance(v, int) and abs(v) < 2**31 else st.just(v)
    )


def _risky(name: str, cheap: bool) -> st.SearchStrategy[Any]:
    if name in RANGES:
        return _risky_float(name, *RANGES[name])
    if name in ("delivery_reward", "tick_cost"):
        return _risky_float(name, -1e6, 1e6)
    # (low, high, largest valid value drawn by the default / the slow profile): valid values at
    # the size limits cost seconds per reset; test_the_size_limits_themselves covers them.
    big = {"n_robots": (1, MAX_ROBOTS, 8, 64), "n_objects": (0, MAX_OBJECTS, 12, 64),
           "n_max": (1, MAX_ROBOTS, 8, 64), "max_cycles": (1, 10**9, 50, 10**9),
           "latency": (1, 10**6, 30, 10**6), "wait_timeout": (1, 10**9, 600, 10**9),
           "blocked_timeout": (1, 10**9, 80, 10**9)}  # fmt: skip
    if name in big:
        low, high, cheap_high, slow_high = big[name]
        return _risky_int(low, high, cheap_high if cheap else slow_high)
    return SAFE[name] | st.sampled_from(["index ", "no-such-script", "HCP", 0, 1, None])


SCENES = st.sampled_from([
    [((5.0, 5.0), (8.0, 8.0), 1)], [{"location": (5, 5), "destination": (8, 8), "n_required": 2}],
    [ObjectSpec((np.float32(5), 5.0), (8.0, np.int64(8)), np.int64(1))], [], "abc", 5,
    [((5.0, 5.0), (5.1, 5.1), 1)], [((5.0, 5.0), (8.0, 8.0), 1)] * 2, [((0.0, 5.0), (8, 8), 1)],
    [{"location": (5, 5)}], [((5.0, 5.0), (8.0, 8.0), 1.0)], [((5.0, math.nan), (8.0, 8.0), 1)],
])  # fmt: skip


@st.composite
def config_dicts(draw: st.DrawFn, cheap: bool = True) -> tuple[dict[str, Any], bool]:
    """A config dict and whether it was drawn from safe values only."""
    names = draw(st.lists(st.sampled_from(sorted(SAFE)), unique=True, max_size=7))
    config: dict[str, Any] = {}
    safe = True
    for name in names:
        if draw(st.integers(0, 2)) > 0:  # one field in three risky: enough configs get built
            config[name] = draw(SAFE[name])
        else:
            safe = False
            config[name] = draw(_risky(name, cheap) | JUNK)
    if draw(st.integers(0, 5)) == 0:
        safe = False
        config["objects"] = draw(SCENES)
    if safe and config.get("n_robots", 4) < config.get("n_max", 3):
        config["n_max"] = config.get("n_robots", 4)
    return config, safe


def _check_outcome(config: dict[str, Any], safe: bool, steps: int) -> None:
    try:
        env = ost_v0.parallel_env(**config)
    except ValueError as exc:
        message = str(exc)
        assert not safe, f"a safe config was refused: {message}"
        named = [n for n in FIELD_NAMES if re.search(rf"\b{n}\b", message)]
        assert named or "objects[" in message, message
        assert re.search(r">=|<=|<|>|\[|one of|True or False|must|exceed|contradicts", message)
        return
    cfg = env.config
    assert all(type(getattr(cfg, n)) is int for n in INT_FIELDS if getattr(cfg, n) is not None)
    assert all(type(getattr(cfg, n)) is float for n in FLOAT_FIELDS)
    json.dumps(cfg.to_dict())
    assert len(cfg.digest()) == 64
    try:
        run(env, steps)
    except ValueError as exc:  # a random scene the sampler found too crowded: reset() says so
        assert not safe and "too crowded" in str(exc), str(exc)


@settings(max_examples=100, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
@given(drawn=config_dicts())
def test_any_config_runs_or_names_the_field_and_range(drawn: tuple[dict[str, Any], bool]) -> None:
    _check_outcome(*drawn, steps=3)


@pytest.mark.slow
@settings(max_examples=1000, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
@given(drawn=config_dicts(cheap=False))
def test_any_config_runs_or_names_the_field_and_range_big(
    drawn: tuple[dict[str, Any], bool],
) -> None:
    _check_outcome(*drawn, steps=20)


@pytest.mark.slow
def test_the_size_limits_themselves_build_and_run() -> None:
    run(ost_v0.parallel_env(n_robots=MAX_ROBOTS, n_objects=MAX_OBJECTS, area_width=1000.0,
                            area_height=1000.0), 2)  # fmt: skip


def test_the_largest_benchmark_builds_and_runs() -> None:
    side = 20.0 * math.sqrt(256 / 4)
    run(ost_v0.parallel_env(n_robots=256, n_objects=512, area_width=side, area_height=side), 2)
