"""Train one learned module of every robot with a shared PPO policy, compare it with the script.

``python -m train.ppo_module --module cooperation --total-timesteps 512``

One policy acts for every robot (parameter sharing through :class:`train.vec_env.OSTVecEnv`):
sb3-contrib's MaskablePPO for a discrete module (cooperation, search), SB3's PPO for motion.
After training, the policy (deterministic, masked) and the all-scripted env play the same fixed
evaluation seeds; the script prints both, and writes to ``--out``: ``model.zip`` (atomically,
with ``model.zip.sha256`` beside it) and ``result.json``.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import hashlib
import inspect
import io
import itertools
import json
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from sb3_contrib import MaskablePPO
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecMonitor

from ost_env import ost_v0
from ost_env.atomic import write_bytes, write_text
from ost_env.config import OSTConfig
from ost_env.env import OSTParallelEnv
from train.vec_env import OSTVecEnv


@dataclass(frozen=True, kw_only=True)
class Args:
    module: str = "cooperation"
    """The learned module of every robot: cooperation or search (MaskablePPO), motion (PPO)."""
    robots: int = 4
    """N: robots per env; each is one slot of the shared policy."""
    objects: int = 8
    """M: objects per episode."""
    n_max: int = 3
    """Each object needs n_i robots, n_i uniform in 1..n_max."""
    area: float = 20.0
    """Side of the square area (m)."""
    max_cycles: int = 3000
    """Ticks before an episode is truncated (training and evaluation)."""
    step_mode: str = "decision"
    """decision: a step runs scripted ticks until a learned decision is pending; tick: one tick."""
    decision_options: int = 4
    """K: cooperation options a policy sees and may choose."""
    total_timesteps: int = 4096
    """Training budget in slot-steps (one per robot per env step, as SB3 counts them)."""
    n_envs: int = 2
    """Envs stepped together; slots = n_envs * robots."""
    n_steps: int = 64
    """Env steps per slot between two updates (a rollout holds n_steps * slots samples)."""
    batch_size: int = 64
    """PPO minibatch size."""
    n_epochs: int = 4
    """PPO epochs per rollout."""
    learning_rate: float = 3e-4
    """Adam step size."""
    gamma: float = 0.99
    """Discount per env step."""
    seed: int = 0
    """Seed of the policy and of the training envs (env e starts at seed + e)."""
    eval_seeds: tuple[int, ...] = (1000, 1001, 1002)
    """Episode seeds both controllers play after training."""
    torch_threads: int = 1
    """torch threads (small policies: one is fastest on a shared machine)."""
    out: str = "out/ppo_module"
    """Folder for model.zip, model.zip.sha256 and result.json."""

    def __post_init__(self) -> None:
        for name in ("total_timesteps", "n_envs", "n_steps", "batch_size", "n_epochs"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"{name} must be an int >= 1, got {value!r}")
        if not isinstance(self.torch_threads, int) or self.torch_threads < 1:
            raise ValueError(f"torch_threads must be an int >= 1, got {self.torch_threads!r}")
        if not self.eval_seeds or not all(isinstance(s, int) and s >= 0 for s in self.eval_seeds):
            raise ValueError(f"eval_seeds must be non-negative ints, got {self.eval_seeds!r}")
        if not 0 < self.learning_rate < 1 or not 0 < self.gamma <= 1:
            raise ValueError(
                f"learning_rate must be in (0, 1) and gamma in (0, 1], got "
                f"{self.learning_rate!r} and {self.gamma!r}"
            )
        OSTConfig.from_dict(self.env_config())  # env settings fail here, with the env's message

    def env_config(self, learned: bool = True) -> dict[str, Any]:
        """The env's keyword arguments (``learned=False``: the all-scripted baseline)."""
        config: dict[str, Any] = {
            "n_robots": self.robots,
            "n_objects": self.objects,
            "n_max": self.n_max,
            "area_width": self.area,
            "area_height": self.area,
            "max_cycles": self.max_cycles,
        }
        if learned:
            config.update(
                learned_modules=(self.module,),
                step_mode=self.step_mode,
                decision_options=self.decision_options,
            )
        return config


def main(args: Args) -> dict[str, Any]:
    """Train, evaluate against the script, write the checkpoint and result; return the result."""
    torch.set_num_threads(args.torch_threads)
    started = time.perf_counter()
    config = args.env_config()
    venv = VecMonitor(OSTVecEnv.from_config(args.n_envs, seed=args.seed, **config))
    discrete = isinstance(venv.action_space, spaces.Discrete)
    algorithm = MaskablePPO if discrete else PPO
    model: BaseAlgorithm = algorithm(
        "MultiInputPolicy",
        venv,
        n_steps=args.n_steps,
        batch_size=args.batch_size,
        n_epochs=args.n_epochs,
        learning_rate=args.learning_rate,
        gamma=args.gamma,
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    model.learn(total_timesteps=args.total_timesteps)
    train_seconds = time.perf_counter() - started
    episodes = [float(e["r"]) for e in model.ep_info_buffer or ()]
    venv.close()

    env = ost_v0.parallel_env(**config)
    learned = [play(env, seed, model) for seed in args.eval_seeds]
    baseline = ost_v0.parallel_env(**args.env_config(learned=False))
    scripted = [play(baseline, seed, None) for seed in args.eval_seeds]

    out = Path(args.out)
    buffer = io.BytesIO()
    model.save(buffer)
    data = buffer.getvalue()
    digest = hashlib.sha256(data).hexdigest()
    write_bytes(out / "model.zip", data)
    write_text(out / "model.zip.sha256", f"{digest}  model.zip\n")
    result = {
        "args": _jsonable(dataclasses.asdict(args)),
        "algorithm": algorithm.__name__,
        "config_digest": OSTConfig.from_dict(config).digest(),
        "versions": _versions(),
        "train": {
            "timesteps": int(model.num_timesteps),
            "slots": venv.num_envs,
            "seconds": round(train_seconds, 3),
            "episodes_seen": len(episodes),
            "mean_episode_return": float(np.mean(episodes)) if episodes else None,
        },
        "eval": {
            "seeds": list(args.eval_seeds),
            "learned": {"episodes": learned, **summary(learned)},
            "scripted": {"episodes": scripted, **summary(scripted)},
        },
        "checkpoint": {"file": "model.zip", "sha256": digest},
    }
    write_text(out / "result.json", json.dumps(result, indent=2) + "\n")
    _print(result, out)
    return result


def play(env: OSTParallelEnv, seed: int, model: BaseAlgorithm | None) -> dict[str, Any]:
    """One episode of ``env`` on ``seed``: every robot's action from ``model`` (deterministic,
    masked), or the no-op 0 (``model=None``, the all-scripted env)."""
    observations, _ = env.reset(seed=seed)
    team_return = 0.0
    while env.agents:
        actions = {a: 0 for a in env.agents} if model is None else act(env, observations, model)
        observations, rewards, _, _, _ = env.step(actions)
        team_return += rewards[env.possible_agents[0]]
    record = env.episode_record()
    return {
        "seed": seed,
        "completed": record["completed"],
        "ticks": record["ticks"],
        "delivered": record["delivered"],
        "n_objects": record["n_objects"],
        "team_return": round(team_return, 6),
    }


def act(env: OSTParallelEnv, observations: dict[str, Any], model: BaseAlgorithm) -> dict[str, Any]:
    """Every robot's action from the shared policy, as one batch (slot order = robot order)."""
    names = env.possible_agents
    first = observations[names[0]]
    if isinstance(first, dict):
        batch: Any = {k: np.stack([observations[a][k] for a in names]) for k in first}
    else:
        batch = np.stack([observations[a] for a in names])
    if isinstance(model, MaskablePPO):
        masks = np.stack([env.action_mask(a).astype(bool) for a in names])
        chosen, _ = model.predict(batch, action_masks=masks, deterministic=True)
        return {a: int(chosen[j]) for j, a in enumerate(names)}
    chosen, _ = model.predict(batch, deterministic=True)
    return {a: np.asarray(chosen[j], dtype=np.float64) for j, a in enumerate(names)}


def summary(episodes: list[dict[str, Any]]) -> dict[str, float]:
    return {
        "mean_ticks": float(np.mean([e["ticks"] for e in episodes])),
        "mean_delivered": float(np.mean([e["delivered"] for e in episodes])),
        "completed_rate": float(np.mean([e["completed"] for e in episodes])),
        "mean_team_return": float(np.mean([e["team_return"] for e in episodes])),
    }


def load_checkpoint(
    path: str | Path, algorithm: type[BaseAlgorithm], venv: OSTVecEnv | None = None
) -> BaseAlgorithm:
    """The ``algorithm`` model saved at ``path``, after checking it against the sha256 beside it
    (ValueError if they differ: a torn or altered file)."""
    path = Path(path)
    data = path.read_bytes()
    expected = Path(f"{path}.sha256").read_text(encoding="utf-8").split()[0]
    actual = hashlib.sha256(data).hexdigest()
    if actual != expected:
        raise ValueError(f"{path}: sha256 {actual} differs from the recorded {expected}")
    return algorithm.load(io.BytesIO(data), env=venv, device="cpu")


# -- the command line ------------------------------------------------------------------------
def field_docs(cls: type) -> dict[str, str]:
    """Each field's docstring (the string literal under it), for the command line's help."""
    tree = ast.parse(inspect.getsource(cls))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs: dict[str, str] = {}
    for node, after in itertools.pairwise(body):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
        ):
            docs[node.target.id] = " ".join(str(after.value.value).split())
    return docs


def parse_args(argv: list[str] | None = None) -> Args:
    parser = argparse.ArgumentParser(prog="python -m train.ppo_module", description=__doc__)
    docs = field_docs(Args)
    for f in dataclasses.fields(Args):
        flag = "--" + f.name.replace("_", "-")
        default = f.default
        if isinstance(default, tuple):
            parser.add_argument(flag, type=int, nargs="+", default=default, help=docs[f.name])
        else:
            kind = type(default)
            parser.add_argument(flag, type=kind, default=default, help=docs[f.name])
    values = vars(parser.parse_args(argv))
    values["eval_seeds"] = tuple(values["eval_seeds"])
    try:
        return Args(**values)
    except ValueError as exc:
        parser.error(str(exc))
        raise  # parser.error exits; this line is for type checkers


def _print(result: dict[str, Any], out: Path) -> None:
    train, ev = result["train"], result["eval"]
    args = result["args"]
    print(
        f"trained {result['algorithm']} on module {args['module']}: {train['timesteps']} "
        f"slot-steps ({train['slots']} slots) in {train['seconds']:.1f} s"
    )
    print(f"evaluation on seeds {ev['seeds']} (max_cycles {args['max_cycles']}):")
    print(f"  {'':<18}{'learned':>10}{'script':>10}")
    for key, label in (
        ("mean_ticks", "mean ticks"),
        ("mean_delivered", "mean delivered"),
        ("completed_rate", "completed"),
        ("mean_team_return", "team return"),
    ):
        print(f"  {label:<18}{ev['learned'][key]:>10.3f}{ev['scripted'][key]:>10.3f}")
    print(f"checkpoint {out / 'model.zip'} (sha256 {result['checkpoint']['sha256'][:16]}...)")
    print(f"result {out / 'result.json'}")


def _versions() -> dict[str, str]:
    names = ("ost-env", "stable-baselines3", "sb3-contrib", "torch", "gymnasium", "pettingzoo")
    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, tuple):
        return list(value)
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    return value


if __name__ == "__main__":
    main(parse_args())
