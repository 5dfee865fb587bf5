"""A policy trained by ``python -m train`` played by the runner: the same episodes as playing
the model directly in the env (decision step mode there, tick mode in the runner), and a
tampered file rejected as an error record."""

from __future__ import annotations

import shutil

import pytest
import torch

from baselines.controllers import parse_controller
from baselines.runner import Scene, evaluate
from ost_env import ost_v0
from train.args import Args
from train.checkpoints import load_model
from train.policy import act
from train.run import ALGORITHM, train

TINY = ("n_robots=2", "n_objects=2", "n_max=2", "area_width=8.0", "area_height=8.0")
SCENE = {"n_robots": 2, "n_objects": 2, "n_max": 2, "area_width": 8.0, "area_height": 8.0}
FAST = {"n_envs": 1, "n_steps": 16, "batch_size": 16, "n_epochs": 1, "progress": False}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("run")
    args = Args(config=(*TINY, "max_cycles=150"), out=str(out), total_timesteps=64, **FAST)
    train(args)
    return args, out / "model.zip"


def test_checkpoint_plays_the_episodes_the_model_plays_in_the_env(trained):
    args, model_path = trained
    model = load_model(model_path, ALGORITHM[args.algo])
    env = ost_v0.parallel_env(**args.env)  # decision step mode, as trained
    expected = []
    for seed in (0, 1):
        observations, _ = env.reset(seed=seed)
        while env.agents:
            actions = act(env, observations, model) if env.pending() else {}
            actions = {a: actions.get(a, 0) for a in env.agents}
            observations, *_ = env.step(actions)
        r = env.episode_record()
        expected.append((r["ticks"], r["delivered"], r["completed"]))
    controller = parse_controller(str(model_path))
    records = evaluate([controller], [Scene("train", {**SCENE, "max_cycles": 150})], seeds=(0, 1))
    for record, want in zip(records, expected, strict=True):
        assert record["status"] != "error", record["error"]
        assert record["config"]["learned_modules"] == {"cooperation": [0, 1]}
        m = record["metrics"]
        assert (m["ticks"], m["delivered"], m["completed"]) == want


def test_a_tampered_checkpoint_is_an_error_record(trained, tmp_path):
    _, model = trained
    bad = tmp_path / "run" / "model.zip"
    bad.parent.mkdir()
    data = bytearray(model.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad.write_bytes(bytes(data))
    for name in ("model.zip.sha256", "run.json"):
        shutil.copy(model.parent / name, bad.parent / name)
    scene = Scene("train", {**SCENE, "max_cycles": 150})
    record = evaluate([parse_controller(str(bad))], [scene], seeds=[0])[0]
    assert record["status"] == "error"
    assert "sha256" in record["error"] and "differs from the recorded" in record["error"]
