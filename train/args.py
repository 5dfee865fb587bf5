"""The arguments of a training run (``python -m train``): one dataclass, its command line."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ost_env.config import MODULES, OSTConfig

ALGORITHMS = ("maskable-ppo", "ppo", "sac")
DEFAULT_ALGORITHM = {"cooperation": "maskable-ppo", "search": "maskable-ppo", "motion": "ppo"}
# cooperation and search decide rarely: a step per decision; motion moves on every tick
DEFAULT_STEP_MODE = {"cooperation": "decision", "search": "decision", "motion": "tick"}
SCENE = {"n_robots": 4, "n_objects": 8, "n_max": 3, "max_cycles": 3000}
"""The env settings every run starts from (the default scene, shorter episodes); ``--config``
overrides any of them and sets any other ``OSTConfig`` field."""


@dataclass(frozen=True, kw_only=True)
class Args:
    module: str = "cooperation"
    """The learned module: cooperation, search or motion."""
    robots: str = "all"
    """Which robots learn: all (one shared policy over every robot), one index (the
    single-learner env ost/ObjectSortingModule-v0) or several, comma separated (one shared
    policy over those; the others run the script)."""
    algo: str = ""
    """maskable-ppo (default for cooperation and search), ppo (default for motion; on a
    discrete module only with --config illegal_action=noop) or sac (motion only)."""
    total_timesteps: int = 20_000
    """Training budget in SB3 timesteps (one per learning robot per env step); 0 saves the
    untrained policy, a baseline that learned nothing."""
    seed: int = 0
    """Seed of the policy and the envs (env e starts at episode seed seed + e)."""
    out: str = "runs/train"
    """The run folder: run.json, tb/ (TensorBoard), checkpoints/, model.zip, train.json."""
    config: tuple[str, ...] = ()
    """Env settings as key=value (Python literals), over n_robots=4 n_objects=8 n_max=3
    max_cycles=3000; step_mode defaults to decision (tick for motion)."""
    resume: bool = False
    """Continue the run in --out from its last checkpoint (the same arguments required)."""
    n_envs: int = 2
    """Envs stepped together."""
    n_steps: int = 128
    """Env steps per slot between two PPO updates."""
    batch_size: int = 64
    """Minibatch size."""
    n_epochs: int = 4
    """PPO epochs per rollout."""
    learning_rate: float = 3e-4
    """Adam step size."""
    gamma: float = 0.99
    """Discount per env step."""
    checkpoint_every: int = 10_000
    """Timesteps between two resumable checkpoints (one is also written at the end)."""
    torch_threads: int = 1
    """torch threads (small policies: one is fastest)."""
    progress: bool = True
    """A progress bar with ETA on stderr."""
    env: dict[str, Any] = field(init=False, default_factory=dict)
    """The env settings (SCENE, the step mode, the learned module and --config), checked."""

    def __post_init__(self) -> None:
        if self.module not in MODULES:
            raise ValueError(f"module must be one of {MODULES}, got {self.module!r}")
        if (
            not isinstance(self.total_timesteps, int)
            or isinstance(self.total_timesteps, bool)
            or self.total_timesteps < 0
        ):
            raise ValueError(
                f"total_timesteps must be an int >= 0 (0 saves the untrained policy), got "
                f"{self.total_timesteps!r}"
            )
        for name in (
            "n_envs",
            "n_steps",
            "batch_size",
            "n_epochs",
            "checkpoint_every",
            "torch_threads",
        ):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"{name} must be an int >= 1, got {value!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an int >= 0, got {self.seed!r}")
        if not 0 < self.learning_rate < 1 or not 0 < self.gamma <= 1:
            raise ValueError(
                f"learning_rate must be in (0, 1) and gamma in (0, 1], got "
                f"{self.learning_rate!r} and {self.gamma!r}"
            )
        algo = self.algo or DEFAULT_ALGORITHM[self.module]
        if algo not in ALGORITHMS:
            raise ValueError(f"algo must be one of {ALGORITHMS}, got {self.algo!r}")
        object.__setattr__(self, "algo", algo)
        env = {**SCENE, "step_mode": DEFAULT_STEP_MODE[self.module], **parse_config(self.config)}
        for key in ("learned_modules",):
            if key in env:
                raise ValueError(f"--config {key}=... is set by --module and --robots")
        cfg = OSTConfig.from_dict(env)  # env settings fail here, with the env's own message
        env["learned_modules"] = {self.module: list(self.learner_robots(cfg.n_robots))}
        OSTConfig.from_dict(env)
        object.__setattr__(self, "env", env)
        discrete = self.module != "motion"
        if algo == "sac" and discrete:
            raise ValueError(
                f"sac acts in a Box; module {self.module} is discrete: use maskable-ppo"
            )
        if algo == "maskable-ppo" and not discrete:
            raise ValueError("maskable-ppo needs a discrete module; for motion use ppo or sac")
        if algo == "ppo" and discrete and env.get("illegal_action", "raise") != "noop":
            raise ValueError(
                "ppo samples actions without the mask, which this env rejects: use "
                "maskable-ppo, or add --config illegal_action=noop (masked-out choices fall back "
                "to the script)"
            )

    def learner_robots(self, n_robots: int) -> tuple[int, ...]:
        """The learning robots' indices."""
        if self.robots == "all":
            return tuple(range(n_robots))
        try:
            robots = tuple(int(r) for r in self.robots.split(","))
        except ValueError:
            raise ValueError(
                f"robots must be 'all' or robot indices like 0 or 0,2; got {self.robots!r}"
            ) from None
        if len(set(robots)) != len(robots) or not all(0 <= r < n_robots for r in robots):
            raise ValueError(
                f"robots must be distinct indices in 0..{n_robots - 1}, got {self.robots!r}"
            )
        return robots

    @property
    def single_learner(self) -> bool:
        """One robot learns: the single-learner Gymnasium env."""
        return self.robots != "all" and "," not in self.robots

    def to_json(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["config"] = list(self.config)
        return out


def parse_config(items: Sequence[str]) -> dict[str, Any]:
    """``["n_robots=3", "latency=2"]`` -> ``{"n_robots": 3, "latency": 2}`` (values are
    Python literals; a bare word is a string)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key.isidentifier():
            raise ValueError(f"--config takes key=value, got {item!r}")
        try:
            value: Any = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            value = text  # a bare word: priority=object-size, script=hcp
        out[key] = value
    return out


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


def parser() -> argparse.ArgumentParser:
    out = argparse.ArgumentParser(
        prog="python -m train",
        description="Train one module of the OST's robots with stable-baselines3.",
    )
    docs = field_docs(Args)
    for f in dataclasses.fields(Args):
        if not f.init:
            continue
        flag = "--" + f.name.replace("_", "-")
        default = f.default
        if isinstance(default, bool):
            out.add_argument(
                flag, action=argparse.BooleanOptionalAction, default=default, help=docs[f.name]
            )
        elif f.name == "config":
            out.add_argument(flag, nargs="*", default=[], metavar="KEY=VALUE", help=docs[f.name])
        else:
            out.add_argument(flag, type=type(default), default=default, help=docs[f.name])
    return out


def parse_args(argv: Sequence[str] | None = None) -> Args:
    p = parser()
    values = vars(p.parse_args(argv))
    values["config"] = tuple(values["config"])
    try:
        return Args(**values)
    except ValueError as exc:
        p.error(str(exc))
        raise  # parser.error exits; this line is for type checkers
