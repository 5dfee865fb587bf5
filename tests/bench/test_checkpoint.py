"""A checkpoint of train.ppo_module played by the runner: the same episodes train's own
evaluation played (decision step mode there, tick mode here), and a tampered file rejected."""

from __future__ import annotations

import pytest

from baselines.controllers import parse_controller
from baselines.runner import Scene, evaluate
from train.ppo_module import Args, main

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


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    args = Args(module="cooperation", out=str(out), **TINY)
    return args, main(args), out / "model.zip"


def test_checkpoint_plays_the_episodes_train_evaluated(trained):
    args, result, model = trained
    scene_config = {k: v for k, v in args.env_config(learned=False).items() if k != "script"}
    controller = parse_controller(str(model))
    records = evaluate([controller], [Scene("train", scene_config)], seeds=args.eval_seeds)
    for record, episode in zip(records, result["eval"]["learned"]["episodes"], strict=True):
        assert record["status"] != "error", record["error"]
        assert record["config"]["learned_modules"] == {"cooperation": [0, 1]}
        m = record["metrics"]
        assert (m["ticks"], m["delivered"], m["completed"]) == (
            episode["ticks"],
            episode["delivered"],
            episode["completed"],
        )


def test_a_tampered_checkpoint_is_an_error_record(trained, tmp_path):
    args, _, model = trained
    bad = tmp_path / "run" / "model.zip"
    bad.parent.mkdir()
    data = bytearray(model.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad.write_bytes(bytes(data))
    for name in ("model.zip.sha256", "result.json"):
        (bad.parent / name).write_bytes((model.parent / name).read_bytes())
    scene = Scene(
        "train", {k: v for k, v in args.env_config(learned=False).items() if k != "script"}
    )
    record = evaluate([parse_controller(str(bad))], [scene], seeds=[0])[0]
    assert record["status"] == "error"
    assert "sha256" in record["error"] and "differs from the recorded" in record["error"]
