"""One training run: a module of the OST's robots learned with stable-baselines3.

``python -m train --module cooperation --total-timesteps 20000 --seed 0 --out runs/coop``

Read top to bottom: build the envs (one shared policy over the learning robots, or the
single-learner Gymnasium env for one robot), build or resume the algorithm, learn with a
progress bar, TensorBoard figures and resumable checkpoints, then save the policy. The run
folder holds ``run.json`` (arguments, the full env config and its digest, package versions),
``tb/`` (TensorBoard), ``checkpoints/``, ``model.zip`` with ``model.zip.sha256``, and
``train.json`` (what the run did).
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from sb3_contrib import MaskablePPO
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

import ost_env
from baselines.records import versions
from ost_env.atomic import write_text
from ost_env.config import OSTConfig
from train.args import Args
from train.callbacks import Checkpoints, EpisodeFigures, ProgressBar
from train.checkpoints import latest_checkpoint, resume, save_model
from train.vec_env import OSTVecEnv

ALGORITHM: dict[str, type[BaseAlgorithm]] = {"maskable-ppo": MaskablePPO, "ppo": PPO, "sac": SAC}
TRAINING_PACKAGES = ("stable-baselines3", "sb3-contrib", "torch")


def make_envs(args: Args) -> VecEnv:
    """The training envs: SB3 timesteps are learning-robot steps either way."""
    if args.single_learner:
        config = {k: v for k, v in args.env.items() if k != "learned_modules"}
        return make_vec_env(
            ost_env.SINGLE_LEARNER_ID,
            n_envs=args.n_envs,
            seed=args.seed,
            env_kwargs={
                **config,
                "module": args.module,
                "robot": int(args.robots),
                "record_in_infos": True,  # the episode figures read the record from the infos
            },
        )
    robots = OSTVecEnv.from_config(
        args.n_envs,
        seed=args.seed,
        robots=args.learner_robots(args.env["n_robots"]),
        **args.env,
    )
    return VecMonitor(robots)


def make_model(args: Args, envs: VecEnv) -> BaseAlgorithm:
    common: dict[str, Any] = {
        "learning_rate": args.learning_rate,
        "gamma": args.gamma,
        "batch_size": args.batch_size,
        "seed": args.seed,
        "device": "cpu",
        "verbose": 0,
        "tensorboard_log": None,  # set with the logger in train()
    }
    if args.algo == "sac":
        return SAC("MultiInputPolicy", envs, **common)
    on_policy = MaskablePPO if args.algo == "maskable-ppo" else PPO
    return on_policy(
        "MultiInputPolicy", envs, n_steps=args.n_steps, n_epochs=args.n_epochs, **common
    )


def run_record(args: Args) -> dict[str, Any]:
    config = OSTConfig.from_dict(args.env)
    return {
        "args": args.to_json(),
        "env_config": config.to_dict(),
        "config_digest": config.digest(),
        "algorithm": ALGORITHM[args.algo].__name__,
        "versions": versions(TRAINING_PACKAGES),
    }


def _check_resumable(args: Args, out: Path) -> None:
    stored = json.loads((out / "run.json").read_text(encoding="utf-8"))["args"]
    given = args.to_json()
    differ = sorted(k for k in given if k not in ("resume", "progress") and stored[k] != given[k])
    if differ:
        raise ValueError(
            f"--resume: {out}/run.json was made with other arguments ({', '.join(differ)}: "
            f"{[stored[k] for k in differ]} there, {[given[k] for k in differ]} now); resume "
            "with the same arguments, or train into a new --out"
        )


def train(args: Args, callbacks: Sequence[BaseCallback] = ()) -> dict[str, Any]:
    """Train (or resume) the run ``args`` describe; returns what ``train.json`` holds.
    ``callbacks`` run after the run's own (progress, figures, checkpoints)."""
    torch.set_num_threads(args.torch_threads)
    out = Path(args.out)
    checkpoints = out / "checkpoints"
    last = None
    if args.resume:
        if not (out / "run.json").is_file():
            raise ValueError(f"--resume: {out} holds no run (no run.json)")
        _check_resumable(args, out)
        last = latest_checkpoint(checkpoints)
        if last is None:
            raise ValueError(f"--resume: {checkpoints} holds no checkpoint yet; start afresh")
    elif (out / "run.json").exists():
        raise ValueError(f"{out} holds a run already: --resume it, or choose another --out")
    else:
        write_text(out / "run.json", json.dumps(run_record(args), indent=2) + "\n")

    if last is None:
        model = make_model(args, make_envs(args))
    else:
        model, _ = resume(last, ALGORITHM[args.algo])
    model.set_logger(configure(str(out / "tb"), ["tensorboard", "csv"]))
    saver = Checkpoints(checkpoints, args.checkpoint_every)
    figures = EpisodeFigures()
    own: list[BaseCallback] = [saver, figures]
    if args.progress:
        own.append(ProgressBar(args.total_timesteps))
    remaining = args.total_timesteps - model.num_timesteps
    started = time.perf_counter()
    if remaining > 0:
        # reset_num_timesteps=False: SB3 counts the schedule (learning rate, clip range) over
        # num_timesteps + remaining, the run's total, as an uninterrupted run does
        try:
            model.learn(
                remaining, callback=CallbackList([*own, *callbacks]), reset_num_timesteps=False
            )
        finally:
            model.logger.close()
    else:  # nothing left to learn (or --total-timesteps 0): save the policy as it stands
        saver.init_callback(model)
        model.logger.close()
    seconds = time.perf_counter() - started
    saver.save_now()
    digest = save_model(model, out / "model.zip")
    summary = {
        "timesteps": int(model.num_timesteps),
        "seconds": round(seconds, 3),
        "resumed_from": None if last is None else last.timesteps,
        "episodes": figures.episodes,
        "decisions": figures.decisions,
        "model": {"file": "model.zip", "sha256": digest},
        "checkpoint": saver.saved[-1].name,
    }
    write_text(out / "train.json", json.dumps(summary, indent=2) + "\n")
    print(
        f"trained {ALGORITHM[args.algo].__name__} on {args.module} (robots {args.robots}): "
        f"{summary['timesteps']:,} timesteps in {seconds:.1f} s, {figures.episodes} episodes; "
        f"{out / 'model.zip'}",
        file=sys.stdout,
    )
    model.get_env().close()  # type: ignore[union-attr]
    return summary
