"""``python -m train.evaluate``: the learned policy, the script and a random policy for the same
module on the same seeds, through the shared runner; the table and figures written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from baselines.controllers import RandomController, ScriptController
from train.args import Args
from train.evaluate import (
    baseline_for,
    baseline_label,
    controllers_for,
    find_model,
    parse_seeds,
    scene_for,
    write_gifs,
)
from train.run import train

TINY = ("n_robots=3", "n_objects=2", "n_max=2", "area_width=8.0", "area_height=8.0")
FAST = {"n_envs": 1, "n_steps": 16, "batch_size": 16, "n_epochs": 1, "progress": False}


def tiny_run(
    out: Path, timesteps: int = 32, module: str = "search", cycles: int = 200, every: int = 10_000
) -> Path:
    torch.set_num_threads(1)
    config = (*TINY, f"max_cycles={cycles}")
    train(
        Args(
            module=module,
            robots="0,2",
            config=config,
            out=str(out),
            total_timesteps=timesteps,
            checkpoint_every=every,
            **FAST,
        )
    )
    return out


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    return tiny_run(tmp_path_factory.mktemp("run"))


def test_the_random_policy_is_for_the_same_module_robots_and_scene(run: Path) -> None:
    learned, script, random = controllers_for(run / "model.zip")
    assert isinstance(script, ScriptController) and script.script == "hcp"
    assert random == RandomController(module="search", decision_options=4, robots=(0, 2))
    scene = scene_for(run / "model.zip")
    assert scene.config["n_robots"] == 3 and scene.config["max_cycles"] == 200
    overrides = learned.env_overrides(scene.config)
    assert overrides["learned_modules"] == {"search": [0, 2]}
    assert random.env_overrides(scene.config)["learned_modules"] == {"search": [0, 2]}


def test_evaluate_writes_the_table_the_records_and_the_figures(run: Path, tmp_path: Path) -> None:
    out = tmp_path / "eval"
    command = [sys.executable, "-W", "error", "-m", "train.evaluate", str(run)]
    command += ["--seeds", "0-2", "--out", str(out)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    table = (out / "evaluation.md").read_text()
    for label in ("| learned |", "| script |", "| random |"):
        assert label in table
    records = json.loads((out / "records.json").read_text())
    assert len(records) == 9 and {r["seed"] for r in records} == {0, 1, 2}
    by = {(r["controller"], r["seed"]): r for r in records}
    # the script's episodes are the all-scripted env's: no learned module, no decisions
    assert all(by[("hcp", s)]["metrics"]["decisions"] == 0 for s in (0, 1, 2))
    assert all(r["metrics"]["decisions"] > 0 for r in records if r["controller"] != "hcp")
    assert (out / "completion.png").stat().st_size > 1000
    assert (out / "learning_curve.png").stat().st_size > 1000


@pytest.mark.parametrize(
    "text,message", [("5-1", "distinct"), ("a", "look like"), ("1,1", "distinct")]
)
def test_bad_seeds_are_errors(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_seeds(text)


def test_a_baseline_run_is_a_row_of_its_own(run: Path, tmp_path: Path) -> None:
    """``--baseline``: the untrained policy (``--total-timesteps 0``) played on the same seeds."""
    zero = tiny_run(tmp_path / "untrained", timesteps=0)
    out = tmp_path / "eval"
    command = [sys.executable, "-W", "error", "-m", "train.evaluate", str(run)]
    command += ["--seeds", "0-1", "--out", str(out), "--baseline", str(zero)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    assert "| baseline untrained (0 timesteps) |" in (out / "evaluation.md").read_text()
    records = json.loads((out / "records.json").read_text())
    assert len(records) == 8  # learned, script, random and the baseline, 2 seeds each
    mine = [r for r in records if r["controller"] == "ckpt-untrained-model"]
    assert [r["seed"] for r in sorted(mine, key=lambda r: r["seed"])] == [0, 1]
    assert all(r["metrics"]["decisions"] > 0 for r in mine)


def test_a_baseline_of_another_module_or_config_is_refused(run: Path, tmp_path: Path) -> None:
    other_module = tiny_run(tmp_path / "coop", timesteps=0, module="cooperation")
    with pytest.raises(ValueError, match="same module and robots"):
        baseline_for(run / "model.zip", other_module)
    other_config = tiny_run(tmp_path / "long", timesteps=0, cycles=300)
    with pytest.raises(ValueError, match="env config differs"):
        baseline_for(run / "model.zip", other_config)
    with pytest.raises(ValueError, match=r"no model\.zip"):
        baseline_for(run / "model.zip", tmp_path / "nothing")


def test_the_gifs_show_the_episodes_the_table_counts(run: Path, tmp_path: Path) -> None:
    """``--gif SEED``: the learned and the scripted episode of that seed, each the episode the
    evaluation runner plays for the same controller and seed (same length, same deliveries)."""
    from PIL import Image

    from baselines.runner import evaluate

    controllers = controllers_for(run / "model.zip")
    scene = scene_for(run / "model.zip")
    gifs = write_gifs(controllers, scene, 1, tmp_path)
    assert [p.name for p in gifs] == ["learned-1.gif", "script-1.gif"]
    played = evaluate(controllers[:2], [scene], [1])
    for (path, record), counted in zip(gifs.items(), played, strict=True):
        with Image.open(path) as image:
            assert image.format == "GIF" and image.n_frames >= 2
        assert record["ticks"] == counted["metrics"]["ticks"]
        assert record["delivered"] == counted["metrics"]["delivered"]


def test_a_resumable_checkpoint_is_evaluated_like_a_run(tmp_path: Path) -> None:
    """``RUN/checkpoints/ckpt-N`` plays its own weights (verified by its manifest) on the run's
    config; its table goes to ``RUN/eval-ckpt-N``; an altered checkpoint file is refused."""
    from baselines.checkpoint import load_policy

    run = tiny_run(tmp_path / "run", timesteps=64, every=16)
    ckpt = run / "checkpoints" / "ckpt-000000000032"
    model = find_model(ckpt)
    learned, _, _ = controllers_for(model)
    assert scene_for(model) == scene_for(run / "model.zip")
    assert baseline_label(learned) == "baseline run ckpt-000000000032 (32 timesteps)"
    command = [sys.executable, "-W", "error", "-m", "train.evaluate", str(ckpt), "--seeds", "0"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    records = json.loads((run / "eval-ckpt-000000000032" / "records.json").read_text())
    assert len(records) == 3 and records[0]["metrics"]["decisions"] > 0
    model.write_bytes(model.read_bytes() + b"x")
    with pytest.raises(ValueError, match="differs from the recorded"):
        load_policy(model)
