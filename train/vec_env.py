"""Parameter sharing for stable-baselines3: every learning robot of one or more OST envs is a
VecEnv slot.

Slot ``e * N + j`` is the j-th learning robot of env ``e`` (N learning robots per env: every robot,
or the ``robots`` given), so ``num_envs = n_envs * N`` and one policy acts for each of them; the
other robots answer with the script's choice (``env.scripted_action``). Each step sends every
slot's action to its robot; every slot gets its env's team reward. When an env's episode ends all
its slots are done together (``TimeLimit.truncated`` says whether it was the time limit), their
infos carry the ``terminal_observation`` and the env's episode record under ``"ost_episode"``
(``info["episode"]`` is SB3's monitors'), and the env is reset at once with its next seed.

Why not SuperSuit: 3.11 cannot be seeded, replays identical episodes in its copies, reports
truncation as termination and hides the action masks (shared/notes/engineering.md).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from ost_env import ost_v0
from ost_env.env import EPISODE_KEY, OSTParallelEnv


class RobotSlot:
    """One slot: a robot of an env. ``get_attr`` and ``env_method`` look a name up here first
    (``env``, ``agent``, ``robot``, ``action_masks``), then on the slot's env."""

    def __init__(self, env: OSTParallelEnv, robot: int) -> None:
        self.env = env
        self.robot = robot
        self.agent = env.possible_agents[robot]

    def action_masks(self) -> NDArray[np.bool_]:
        """This robot's discrete actions open now (sb3-contrib's MaskablePPO reads it)."""
        return self.env.action_mask(self.agent).astype(bool)


class OSTVecEnv(VecEnv):
    """An SB3 ``VecEnv`` over every robot of the envs ``env_fns`` build (all alike).

    Seeds: ``seed(s)`` (or ``seed=s`` here) gives env ``e`` the seed ``s + e`` for its next
    episode, and its k-th episode after that the seed ``s + e + k * n_envs``, so no two
    episodes of one run share a seed. Unseeded, each env's first episode draws fresh entropy and
    its later ones follow from it (the env's own stream of seeds).
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], OSTParallelEnv]],
        seed: int | None = None,
        robots: Sequence[int] | None = None,
    ) -> None:
        if len(env_fns) == 0:
            raise ValueError("env_fns must build at least one env")
        self.envs = [fn() for fn in env_fns]
        first = self.envs[0]
        n_all = len(first.possible_agents)
        learners = tuple(range(n_all)) if robots is None else tuple(robots)
        if (
            not learners
            or len(set(learners)) != len(learners)
            or not all(isinstance(r, int) and 0 <= r < n_all for r in learners)
        ):
            raise ValueError(
                f"robots must be distinct robot indices in 0..{n_all - 1}, got {robots!r}"
            )
        self.learners = learners
        """The robots (indices) that are slots, in slot order within an env."""
        agent = first.possible_agents[learners[0]]
        obs_space, act_space = first.observation_space(agent), first.action_space(agent)
        for e, env in enumerate(self.envs):
            if not isinstance(env, OSTParallelEnv):
                raise TypeError(f"env_fns[{e}] built {type(env).__name__}, not an OSTParallelEnv")
            if env.possible_agents != first.possible_agents or any(
                env.observation_space(a) != obs_space or env.action_space(a) != act_space
                for a in env.possible_agents
            ):
                raise ValueError(
                    f"env_fns[{e}] builds an env with other agents or spaces than env_fns[0]; "
                    "every env of one OSTVecEnv must have the same robots and spaces"
                )
        if not isinstance(act_space, spaces.Discrete | spaces.Box):
            raise ValueError(
                f"the action space is {act_space}: SB3 takes Discrete or Box actions only; "
                "learn motion and a discrete module in separate runs"
            )
        self.n_robots = len(learners)  # slots per env
        self.slots = [RobotSlot(env, r) for env in self.envs for r in learners]
        super().__init__(len(self.slots), obs_space, act_space)
        self._keys: tuple[str, ...] | None = (
            tuple(obs_space.spaces) if isinstance(obs_space, spaces.Dict) else None
        )
        self._base: list[int | None] = [None] * len(self.envs)
        self._episodes = [0] * len(self.envs)
        self._actions: NDArray[Any] | None = None
        self._obs = self._empty_obs()
        if seed is not None:
            self.seed(seed)

    @classmethod
    def from_config(
        cls,
        n_envs: int = 1,
        seed: int | None = None,
        robots: Sequence[int] | None = None,
        **config: Any,
    ) -> OSTVecEnv:
        """``n_envs`` copies of ``ost_v0.parallel_env(**config)``."""
        if not isinstance(n_envs, int) or isinstance(n_envs, bool) or n_envs < 1:
            raise ValueError(f"n_envs must be an int >= 1, got {n_envs!r}")
        return cls([lambda: ost_v0.parallel_env(**config)] * n_envs, seed=seed, robots=robots)

    # -- seeding ---------------------------------------------------------------------------
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Env ``e`` gets ``seed + e`` at its next reset; returns each slot's env seed."""
        if seed is None:  # fresh entropy, not the global numpy generator
            seed = int(np.random.SeedSequence().generate_state(1)[0])
        if not isinstance(seed, int | np.integer) or isinstance(seed, bool) or seed < 0:
            raise ValueError(f"seed must be a non-negative int or None, got {seed!r}")
        self._base = [int(seed) + e for e in range(len(self.envs))]
        self._episodes = [0] * len(self.envs)
        return [self._base[s // self.n_robots] for s in range(self.num_envs)]

    def _next_seed(self, e: int) -> int | None:
        base = self._base[e]
        k = self._episodes[e]
        self._episodes[e] = k + 1
        return None if base is None else base + k * len(self.envs)

    # -- the VecEnv API --------------------------------------------------------------------
    def reset(self) -> VecEnvObs:
        for e in range(len(self.envs)):
            self._reset_env(e)
        self._reset_options()
        return self._copy_obs()

    def step_async(self, actions: NDArray[Any]) -> None:
        self._actions = self._checked(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async(): call step(actions)")
        actions, self._actions = self._actions, None
        n = self.n_robots
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = []
        for e, env in enumerate(self.envs):
            names = self._names(env)
            step = {a: env.scripted_action(a) for a in env.agents}  # robots that are no slot
            step.update({a: self._action(actions[e * n + j]) for j, a in enumerate(names)})
            observations, rews, terms, truncs, env_infos = env.step(step)
            for j, a in enumerate(names):
                rewards[e * n + j] = rews[a]
                infos.append(dict(env_infos[a]))
            if env.agents:
                self._store(e, observations)
                continue
            record = env.episode_record()
            for j, a in enumerate(names):  # the episode ended: every slot of the env is done
                dones[e * n + j] = True
                infos[e * n + j][EPISODE_KEY] = copy.deepcopy(record)
                infos[e * n + j]["terminal_observation"] = _copy(observations[a])
                infos[e * n + j]["TimeLimit.truncated"] = bool(truncs[a] and not terms[a])
            self._reset_env(e)
        return self._copy_obs(), rewards, dones, infos

    def action_masks(self) -> NDArray[np.bool_]:
        """(num_envs, n) bool: each slot's open discrete actions."""
        return np.stack([slot.action_masks() for slot in self.slots])

    def close(self) -> None:
        for env in self.envs:
            env.close()

    def get_images(self) -> Sequence[NDArray[Any] | None]:
        images = [env.render() if env.render_mode == "rgb_array" else None for env in self.envs]
        return [images[s // self.n_robots] for s in range(self.num_envs)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of each slot (see :class:`RobotSlot`), else of the slot's env."""
        return [self._lookup(self.slots[i], attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Sets the attribute on the envs of the slots ``indices`` (once per env)."""
        for env in self._envs_of(indices):
            setattr(env, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Calls a slot's method (``action_masks``) per slot; an env's method once per env,
        its result repeated for each of the env's slots asked for."""
        out: list[Any] = []
        done: dict[int, Any] = {}
        for i in self._get_indices(indices):
            slot = self.slots[i]
            if hasattr(slot, method_name):
                out.append(getattr(slot, method_name)(*method_args, **method_kwargs))
                continue
            if id(slot.env) not in done:
                method = getattr(slot.env, method_name)
                done[id(slot.env)] = method(*method_args, **method_kwargs)
            out.append(done[id(slot.env)])
        return out

    def env_is_wrapped(
        self,
        wrapper_class: type[gymnasium.Wrapper[Any, Any, Any, Any]],
        indices: VecEnvIndices = None,
    ) -> list[bool]:
        return [False for _ in self._get_indices(indices)]  # PettingZoo envs, no Gymnasium wrappers

    # -- helpers ---------------------------------------------------------------------------
    def _reset_env(self, e: int) -> None:
        options = self._options[e * self.n_robots] or None
        observations, infos = self.envs[e].reset(seed=self._next_seed(e), options=options)
        for j, a in enumerate(self._names(self.envs[e])):
            self.reset_infos[e * self.n_robots + j] = infos[a]
        self._store(e, observations)

    def _checked(self, actions: object) -> NDArray[Any]:
        """The actions as an array, checked (shape, type, bounds, masks) before any env moves."""
        space = self.action_space
        array = np.asarray(actions)
        if isinstance(space, spaces.Discrete):
            if array.shape != (self.num_envs,) or array.dtype.kind not in "iu":
                raise ValueError(
                    f"actions must be {self.num_envs} integers (one per slot), got shape "
                    f"{array.shape} of {array.dtype}"
                )
            if not all(env.config.illegal_action == "noop" for env in self.envs):
                masks = self.action_masks()
                inside = (array >= 0) & (array < space.n)
                legal = inside & masks[np.arange(self.num_envs), np.where(inside, array, 0)]
                bad = np.flatnonzero(~legal)
                if bad.size:
                    s = int(bad[0])
                    raise ValueError(
                        f"action {int(array[s])} of slot {s} ({self.slots[s].agent} of env "
                        f"{s // self.n_robots}) is not open in its mask; open: "
                        f"{np.flatnonzero(masks[s]).tolist()}"
                    )
            return array
        assert isinstance(space, spaces.Box)  # for mypy: __init__ admits Discrete or Box only
        shape = (self.num_envs, *space.shape)
        if (
            array.shape != shape
            or array.dtype.kind != "f"
            or not np.isfinite(array).all()
            or (array < space.low).any()
            or (array > space.high).any()
        ):
            raise ValueError(
                f"actions must be floats of shape {shape} in [{space.low.min()}, "
                f"{space.high.max()}], got shape {array.shape} of {array.dtype}"
            )
        return array

    def _action(self, value: NDArray[Any]) -> Any:
        if isinstance(self.action_space, spaces.Discrete):
            return int(value)
        return np.asarray(value, dtype=np.float64)

    def _empty_obs(self) -> dict[str, NDArray[Any]] | NDArray[Any]:
        space = self.observation_space
        if isinstance(space, spaces.Dict):
            return {
                k: np.zeros((self.num_envs, *(s.shape or ())), dtype=s.dtype)
                for k, s in space.spaces.items()
            }
        return np.zeros((self.num_envs, *(space.shape or ())), dtype=space.dtype)

    def _store(self, e: int, observations: dict[str, Any]) -> None:
        n = self.n_robots
        for j, a in enumerate(self._names(self.envs[e])):
            if isinstance(self._obs, dict):
                for k in self._obs:
                    self._obs[k][e * n + j] = observations[a][k]
            else:
                self._obs[e * n + j] = observations[a]

    def _names(self, env: OSTParallelEnv) -> list[str]:
        """The agents of ``env`` that are slots, in slot order."""
        return [env.possible_agents[r] for r in self.learners]

    def _copy_obs(self) -> VecEnvObs:
        return _copy(self._obs)

    def _lookup(self, slot: RobotSlot, name: str) -> Any:
        return getattr(slot, name) if hasattr(slot, name) else getattr(slot.env, name)

    def _envs_of(self, indices: VecEnvIndices) -> list[OSTParallelEnv]:
        envs: dict[int, OSTParallelEnv] = {}
        for i in self._get_indices(indices):
            env = self.slots[i].env
            envs.setdefault(id(env), env)
        return list(envs.values())


def _copy(obs: Any) -> Any:
    if isinstance(obs, dict):
        return {k: np.array(v, copy=True) for k, v in obs.items()}
    return np.array(obs, copy=True)
