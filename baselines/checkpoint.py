"""Playing a policy trained by ``python -m train``: the evaluation runner's loader hook.

A checkpoint is a run's ``model.zip`` with ``model.zip.sha256`` beside it and the run's
``run.json`` (the algorithm, the learned module and robots, the env config it was trained on),
or the ``model.zip`` of one of the run's resumable checkpoints
(``RUN/checkpoints/ckpt-N/model.zip``, verified by that folder's ``MANIFEST.sha256``).
:func:`load_policy` verifies the sha256 (:func:`train.checkpoints.load_model`: a torn or altered
file is a ValueError), checks on the first step that the model's observation space is the env's,
and answers each step's pending decisions with the model's deterministic (masked) choice, one
batch for the learning robots. torch and SB3 are imported only here, only when a checkpoint is
played.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.controllers import Policy

ALGORITHMS = ("MaskablePPO", "PPO", "SAC")


@dataclass(frozen=True)
class CheckpointInfo:
    algorithm: str
    module: str
    decision_options: int
    learned: tuple[tuple[str, tuple[int, ...]], ...]
    """The run's learned modules: ((module, robots), ...)."""
    script: str


def run_folder(path: str | Path) -> Path:
    """The run a ``model.zip`` belongs to: its folder, or for a resumable checkpoint
    (``RUN/checkpoints/ckpt-N/model.zip``) the run folder above it."""
    p = Path(path)
    return p.parent.parent.parent if p.parent.parent.name == "checkpoints" else p.parent


def checkpoint_info(path: str | Path) -> CheckpointInfo:
    """What the run's ``run.json`` says; ValueError naming the missing piece."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"checkpoint {str(p)!r}: no such file")
    if not Path(f"{p}.sha256").is_file() and not (p.parent / "MANIFEST.sha256").is_file():
        raise ValueError(
            f"checkpoint {str(p)!r}: no {p.name}.sha256 (nor a checkpoint's MANIFEST.sha256) "
            "beside it"
        )
    run = run_folder(p) / "run.json"
    try:
        data = json.loads(run.read_text(encoding="utf-8"))
        algorithm = str(data["algorithm"])
        module = str(data["args"]["module"])
        env = data["env_config"]
        k = int(env["decision_options"])
        learned = tuple(
            (str(m), tuple(int(r) for r in rs)) for m, rs in env["learned_modules"].items()
        )
        script = str(env["script"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(
            f"checkpoint {str(p)!r}: {run} must be the run.json that python -m train wrote "
            f"beside it (with 'algorithm', 'args.module' and 'env_config'): {exc}"
        ) from None
    if algorithm not in ALGORITHMS:
        raise ValueError(
            f"checkpoint {str(p)!r}: algorithm {algorithm!r} is not one of {ALGORITHMS}"
        )
    return CheckpointInfo(algorithm, module, k, learned, script)


def load_policy(path: str | Path) -> Policy:
    """The checkpoint's policy (sha256 verified now; its spaces checked on the first step)."""
    import numpy as np
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3 import PPO, SAC

    from train.checkpoints import load_model
    from train.policy import act

    torch.set_num_threads(1)  # small policies on a shared machine: one thread is fastest
    info = checkpoint_info(path)
    from stable_baselines3.common.base_class import BaseAlgorithm

    algorithms: dict[str, type[BaseAlgorithm]] = {
        "MaskablePPO": MaskablePPO,
        "PPO": PPO,
        "SAC": SAC,
    }
    algorithm = algorithms[info.algorithm]
    model = load_model(path, algorithm)
    robots = sorted({r for _, rs in info.learned for r in rs})
    checked: list[bool] = []

    def policy(env: Any, observations: Mapping[str, Any]) -> dict[str, Any]:
        if not checked:
            space = env.observation_space(env.possible_agents[robots[0]])
            if space != model.observation_space:
                raise ValueError(
                    f"checkpoint {path}: its observation space {model.observation_space} is not "
                    f"this scene's {space} (trained on another number of robots, objects or "
                    f"learned modules)"
                )
            checked.append(True)
        learners = [env.possible_agents[r] for r in robots]
        chosen = act(env, dict(observations), model, learners)
        pending = env.pending()
        out = {a: env.scripted_action(a) for a in env.agents}  # robots that do not learn
        out.update({a: chosen[a] if a in pending else _noop(chosen[a], np) for a in learners})
        return out

    return policy


def _noop(action: Any, np: Any) -> Any:
    if isinstance(action, int):
        return 0
    return np.zeros(2, dtype=np.float64)
