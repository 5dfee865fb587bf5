"""Checkpoints a training run can be resumed from, written atomically and verified on load.

A checkpoint is a folder ``ckpt-<timesteps>`` holding ``model.zip`` (the SB3 model, with its last
observation and episode buffer), ``venv.pkl`` (the vectorised envs, mid-episode: they pickle),
``rng.pkl`` (the random generators SB3 draws from: torch's and numpy's legacy global one, which
its rollout buffer shuffles with), ``replay_buffer.pkl`` for off-policy algorithms, and
``MANIFEST.sha256`` with every file's sha256. The folder is filled under a temporary name and
renamed into place, then ``latest`` (one line: the folder's name) is replaced atomically, so a
run killed at any moment leaves the previous checkpoint intact. Loading checks every sha256
first: a truncated or altered file is a ``ValueError`` naming it.

The final policy of a run is ``model.zip`` with ``model.zip.sha256`` beside it
(:func:`save_model`, :func:`load_model`).
"""

from __future__ import annotations

import copy
import hashlib
import io
import os
import pickle
import random
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from ost_env.atomic import write_bytes, write_text

MANIFEST = "MANIFEST.sha256"
LATEST = "latest"


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _model_bytes(model: BaseAlgorithm) -> bytes:
    buffer = io.BytesIO()
    model.save(buffer)
    return buffer.getvalue()


def save_model(model: BaseAlgorithm, path: str | os.PathLike[str]) -> str:
    """``model`` to ``path`` (a zip) with ``<path>.sha256`` beside it, both atomically; returns
    the sha256."""
    data = _model_bytes(model)
    digest = _sha256(data)
    write_bytes(path, data)
    write_text(f"{path}.sha256", f"{digest}  {Path(path).name}\n")
    return digest


def verified_bytes(path: str | os.PathLike[str], expected: str | None = None) -> bytes:
    """The bytes of ``path`` after checking their sha256 against ``expected`` or, when not
    given, the ``<path>.sha256`` file beside it. ValueError if they differ or it is missing."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such checkpoint file")
    if expected is None:
        sidecar = Path(f"{path}.sha256")
        manifest = path.parent / MANIFEST
        if not sidecar.is_file() and manifest.is_file():  # a file of a resumable checkpoint
            listed = read_manifest(manifest)
            if path.name not in listed:
                raise ValueError(f"{manifest}: lists no {path.name}; cannot verify the checkpoint")
            expected = listed[path.name]
        elif not sidecar.is_file():
            raise ValueError(f"{path}: {sidecar.name} is missing; cannot verify the checkpoint")
        else:
            fields = sidecar.read_text(encoding="utf-8").split()
            if not fields:
                raise ValueError(f"{sidecar}: empty; cannot verify the checkpoint")
            expected = fields[0]
    data = path.read_bytes()
    actual = _sha256(data)
    if actual != expected:
        raise ValueError(
            f"{path}: sha256 {actual} differs from the recorded {expected} "
            "(the file is truncated or was altered)"
        )
    return data


def load_model(
    path: str | os.PathLike[str], algorithm: type[BaseAlgorithm], env: VecEnv | None = None
) -> BaseAlgorithm:
    """The ``algorithm`` model saved at ``path``, verified against ``<path>.sha256`` first."""
    data = verified_bytes(path)
    return algorithm.load(io.BytesIO(data), env=env, device="cpu")


@dataclass(frozen=True)
class Checkpoint:
    """A verified checkpoint folder."""

    folder: Path
    timesteps: int
    files: dict[str, str]  # file name -> sha256

    def read(self, name: str) -> bytes:
        return verified_bytes(self.folder / name, self.files[name])


def _rng_state() -> bytes:
    state = {"torch": torch.get_rng_state(), "numpy": np.random.get_state()}
    return pickle.dumps({**state, "random": random.getstate()})


def _restore_rng(data: bytes) -> None:
    state = pickle.loads(data)  # our own file, its sha256 checked first
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["random"])


_MONITOR_FIELDS = ("episode_returns", "episode_lengths", "episode_count")


def _envs_bytes(venv: VecEnv) -> bytes:
    """The envs, pickled. SB3's ``VecMonitor`` does not pickle (it keeps a mappingproxy of its
    class): the envs under it are pickled with its episode counters."""
    if isinstance(venv, VecMonitor):
        counters = {k: copy.deepcopy(getattr(venv, k)) for k in _MONITOR_FIELDS}
        return pickle.dumps(("VecMonitor", venv.venv, counters))
    return pickle.dumps(("plain", venv, {}))


def _envs_from(data: bytes) -> VecEnv:
    kind, venv, counters = pickle.loads(data)  # verified, our own file
    if kind == "VecMonitor":
        venv = VecMonitor(venv)
        for key, value in counters.items():
            setattr(venv, key, value)
    return venv


def save_checkpoint(model: BaseAlgorithm, venv: VecEnv, folder: str | os.PathLike[str]) -> Path:
    """A resumable checkpoint of ``model`` training on ``venv`` in ``folder``/ckpt-<timesteps>;
    ``folder``/latest then names it."""
    root = Path(folder)
    name = f"ckpt-{model.num_timesteps:012d}"
    files: dict[str, bytes] = {
        "model.zip": _model_bytes(model),
        "venv.pkl": _envs_bytes(venv),
        "rng.pkl": _rng_state(),
    }
    if isinstance(model, OffPolicyAlgorithm):
        buffer = io.BytesIO()
        pickle.dump(model.replay_buffer, buffer)
        files["replay_buffer.pkl"] = buffer.getvalue()
    staging = root / f".{name}.tmp"
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir(parents=True)
    for file, data in files.items():
        write_bytes(staging / file, data)
    manifest = "".join(f"{_sha256(data)}  {file}\n" for file, data in sorted(files.items()))
    write_text(staging / MANIFEST, manifest)
    final = root / name
    if final.exists():  # the same timesteps saved again (a resumed run): replace it whole
        shutil.rmtree(final)
    os.replace(staging, final)
    write_text(root / LATEST, name + "\n")
    return final


def read_manifest(manifest: Path) -> dict[str, str]:
    """A checkpoint's ``MANIFEST.sha256``: file name -> sha256."""
    files: dict[str, str] = {}
    for line in manifest.read_text(encoding="utf-8").splitlines():
        digest, _, file = line.partition("  ")
        files[file] = digest
    return files


def latest_checkpoint(folder: str | os.PathLike[str]) -> Checkpoint | None:
    """The checkpoint ``folder``/latest names, its manifest read (None when there is none)."""
    root = Path(folder)
    pointer = root / LATEST
    if not pointer.is_file():
        return None
    name = pointer.read_text(encoding="utf-8").strip()
    ckpt = root / name
    manifest = ckpt / MANIFEST
    if not name.startswith("ckpt-") or not manifest.is_file():
        raise ValueError(f"{pointer}: names {name!r}, which is not a complete checkpoint folder")
    files = read_manifest(manifest)
    missing = {"model.zip", "venv.pkl", "rng.pkl"} - set(files)
    if missing:
        raise ValueError(f"{manifest}: lists no {sorted(missing)}")
    return Checkpoint(ckpt, int(name.removeprefix("ckpt-")), files)


def resume(checkpoint: Checkpoint, algorithm: type[BaseAlgorithm]) -> tuple[BaseAlgorithm, Any]:
    """The model and the envs of ``checkpoint``, every file verified, the generators restored:
    training on from here continues the run as if it had never stopped."""
    model_data = checkpoint.read("model.zip")
    venv = _envs_from(checkpoint.read("venv.pkl"))
    # Loaded without its envs (load reseeds the envs it is given, restarting their seed
    # sequence), then given them with force_reset=False: the saved last observation stays and
    # the envs go on mid-episode with their own seed sequence.
    model = algorithm.load(io.BytesIO(model_data), device="cpu")
    model.set_env(venv, force_reset=False)
    if "replay_buffer.pkl" in checkpoint.files and isinstance(model, OffPolicyAlgorithm):
        model.replay_buffer = pickle.loads(checkpoint.read("replay_buffer.pkl"))
    _restore_rng(checkpoint.read("rng.pkl"))
    return model, venv
