"""train.ppo_module: the example trains, evaluates, and writes what it says it writes."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest
from sb3_contrib import MaskablePPO
from stable_baselines3 import PPO

from ost_env import ost_v0
from train.ppo_module import Args, field_docs, load_checkpoint, main, parse_args, play

ROOT = Path(__file__).resolve().parents[2]
TINY = {
    "robots": 2,
    "objects": 2,
    "n_max": 2,
    "area": 8.0,
    "max_cycles": 150,
    "total_timesteps": 64,
    "n_envs": 1,
    "n_steps": 16,
    "batch_size": 16,
    "n_epochs": 1,
    "eval_seeds": (0, 1),
}


@pytest.mark.parametrize(
    "module,algorithm", [("cooperation", MaskablePPO), ("search", MaskablePPO), ("motion", PPO)]
)
def test_main_trains_evaluates_and_writes_a_checked_checkpoint(tmp_path, module, algorithm):
    args = Args(module=module, out=str(tmp_path), **TINY)
    result = main(args)
    assert result["algorithm"] == algorithm.__name__
    assert result["train"]["timesteps"] == 64 and result["train"]["slots"] == 2
    assert json.loads((tmp_path / "result.json").read_text()) == json.loads(json.dumps(result))
    data = (tmp_path / "model.zip").read_bytes()
    digest = hashlib.sha256(data).hexdigest()
    assert (tmp_path / "model.zip.sha256").read_text() == f"{digest}  model.zip\n"
    assert result["checkpoint"]["sha256"] == digest
    assert not [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]

    # the scripted column is the plain env's episodes; the learned one replays from the file
    plain = ost_v0.parallel_env(**args.env_config(learned=False))
    for episode, seed in zip(result["eval"]["scripted"]["episodes"], (0, 1), strict=True):
        plain.reset(seed=seed)
        while plain.agents:
            plain.step({a: 0 for a in plain.agents})
        record = plain.episode_record()
        assert (episode["ticks"], episode["delivered"]) == (record["ticks"], record["delivered"])
    model = load_checkpoint(tmp_path / "model.zip", algorithm)
    env = ost_v0.parallel_env(**args.env_config())
    assert [play(env, s, model) for s in (0, 1)] == result["eval"]["learned"]["episodes"]
    means = result["eval"]["learned"]
    assert means["mean_ticks"] == sum(e["ticks"] for e in means["episodes"]) / 2

    flipped = bytearray(data)
    flipped[len(flipped) // 2] ^= 0xFF
    (tmp_path / "model.zip").write_bytes(bytes(flipped))
    with pytest.raises(ValueError, match="differs from the recorded"):
        load_checkpoint(tmp_path / "model.zip", algorithm)


def test_command_line_arguments():
    args = parse_args(
        ["--module", "motion", "--total-timesteps", "512", "--eval-seeds", "3", "4", "--area", "9"]
    )
    assert args == Args(module="motion", total_timesteps=512, eval_seeds=(3, 4), area=9.0)
    docs = field_docs(Args)
    assert set(docs) == {f.name for f in dataclasses.fields(Args)}  # a docstring per field
    assert all(docs.values())
    for bad in (["--total-timesteps", "0"], ["--n-max", "9"], ["--module", "flying"]):
        with pytest.raises(SystemExit):
            parse_args(bad)


def test_bad_arguments_are_clear_errors():
    for kwargs, message in (
        ({"n_envs": 0}, "n_envs must be an int >= 1"),
        ({"eval_seeds": ()}, "eval_seeds"),
        ({"gamma": 1.5}, "gamma"),
        ({"module": "flying"}, "unknown module 'flying'"),
        ({"robots": 2, "n_max": 3}, "n_max"),
    ):
        with pytest.raises(ValueError, match=message):
            Args(**kwargs)


@pytest.mark.slow
def test_the_documented_command_runs(tmp_path):
    command = [sys.executable, "-m", "train.ppo_module", "--module", "cooperation"]
    command += ["--total-timesteps", "512", "--out", str(tmp_path)]
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    assert "trained MaskablePPO on module cooperation: 512 slot-steps" in done.stdout
    assert (tmp_path / "model.zip").exists() and (tmp_path / "result.json").exists()
