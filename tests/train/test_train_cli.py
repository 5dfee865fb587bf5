"""``python -m train``: every training path runs, a resumed run is the uninterrupted run, a torn
or altered checkpoint is refused, bad arguments are clear errors."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import torch
from sb3_contrib import MaskablePPO
from stable_baselines3.common.callbacks import BaseCallback

from train.args import Args, parse_args
from train.callbacks import ProgressBar
from train.checkpoints import latest_checkpoint, load_model, resume
from train.run import ALGORITHM, train

TINY = (
    "n_robots=2",
    "n_objects=2",
    "n_max=2",
    "area_width=6.0",
    "area_height=6.0",
    "max_cycles=150",
)
FAST: dict[str, Any] = {"n_envs": 1, "n_steps": 16, "batch_size": 16, "n_epochs": 1}


def args(out: Path, **kw: Any) -> Args:
    values: dict[str, Any] = {"config": TINY, "out": str(out), "progress": False, **FAST, **kw}
    return Args(**values)


def weights(model: Any) -> dict[str, bytes]:
    return {k: v.numpy().tobytes() for k, v in model.policy.state_dict().items()}


class Killed(Exception):
    pass


class KillAfterFirstCheckpoint(BaseCallback):
    """Stops training like a kill right after the first checkpoint was written."""

    def __init__(self, folder: Path) -> None:
        super().__init__()
        self.folder = folder

    def _on_rollout_start(self) -> None:
        if latest_checkpoint(self.folder) is not None:
            raise Killed

    def _on_step(self) -> bool:
        return True


@pytest.mark.parametrize(
    "module,robots,algo",
    [
        ("cooperation", "all", ""),
        ("cooperation", "0", ""),
        ("cooperation", "0,1", ""),
        ("search", "all", ""),
        ("search", "1", ""),
        ("motion", "all", ""),
        ("motion", "0", ""),
        ("motion", "all", "sac"),
    ],
)
def test_every_training_path_trains_and_writes_its_run(
    tmp_path: Path, module: str, robots: str, algo: str
) -> None:
    torch.set_num_threads(1)
    extra = {"batch_size": 8} if algo == "sac" else {}
    run = args(tmp_path, module=module, robots=robots, algo=algo, total_timesteps=64, **extra)
    summary = train(run)
    assert summary["timesteps"] >= 64
    record = json.loads((tmp_path / "run.json").read_text())
    assert record["env_config"]["learned_modules"] == {
        module: [0, 1] if robots == "all" else [int(r) for r in robots.split(",")]
    }
    assert record["config_digest"] and record["versions"]["stable-baselines3"]
    assert (tmp_path / "train.json").is_file() and list((tmp_path / "tb").iterdir())
    model = load_model(tmp_path / "model.zip", ALGORITHM[run.algo])
    assert model.num_timesteps == summary["timesteps"]


def test_a_resumed_run_is_the_uninterrupted_run(tmp_path: Path) -> None:
    torch.set_num_threads(1)
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    spec = {"total_timesteps": 96, "checkpoint_every": 32}
    train(args(whole, **spec))
    with pytest.raises(Killed):
        train(args(cut, **spec), callbacks=[KillAfterFirstCheckpoint(cut / "checkpoints")])
    first = latest_checkpoint(cut / "checkpoints")
    assert first is not None and 0 < first.timesteps < 96
    assert not (cut / "model.zip").exists()
    summary = train(args(cut, resume=True, **spec))
    assert summary["resumed_from"] == first.timesteps
    a = MaskablePPO.load(whole / "model.zip", device="cpu")
    b = MaskablePPO.load(cut / "model.zip", device="cpu")
    assert a.num_timesteps == b.num_timesteps == 96
    assert weights(a) == weights(b)  # bit for bit: same episodes, same updates, same schedule
    assert a._n_updates == b._n_updates


def test_an_altered_or_torn_checkpoint_is_refused(tmp_path: Path) -> None:
    torch.set_num_threads(1)
    train(args(tmp_path, total_timesteps=32))
    ckpt = latest_checkpoint(tmp_path / "checkpoints")
    assert ckpt is not None
    target = ckpt.folder / "model.zip"
    data = bytearray(target.read_bytes())
    data[len(data) // 2] ^= 0xFF
    target.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"sha256 .* differs"):
        resume(ckpt, MaskablePPO)
    final = tmp_path / "model.zip"
    final.write_bytes(final.read_bytes()[:100])
    with pytest.raises(ValueError, match="truncated or was altered"):
        load_model(final, MaskablePPO)
    (tmp_path / "model.zip.sha256").unlink()
    with pytest.raises(ValueError, match="missing"):
        load_model(final, MaskablePPO)


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--module", "cooperation", "--algo", "sac"], "sac acts in a Box"),
        (["--module", "motion", "--algo", "maskable-ppo"], "maskable-ppo needs a discrete"),
        (["--module", "search", "--algo", "ppo"], "illegal_action=noop"),
        (["--algo", "dqn"], "algo must be one of"),
        (["--robots", "0,0"], "distinct"),
        (["--robots", "7"], "distinct indices in 0..3"),
        (["--robots", "first"], "robots must be 'all'"),
        (["--config", "learned_modules=()"], "set by --module"),
        (["--config", "n_robots"], "key=value"),
        (["--config", "latency=0"], "latency"),
        (["--module", "planning"], "module must be one of"),
        (["--total-timesteps", "-1"], "total_timesteps must be an int >= 0"),
    ],
)
def test_bad_arguments_are_clear_errors(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit):
        parse_args(argv)
    assert message in capsys.readouterr().err


def test_resume_and_reuse_of_a_run_folder_are_checked(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="holds no run"):
        train(args(tmp_path / "none", resume=True))
    torch.set_num_threads(1)
    train(args(tmp_path, total_timesteps=32))
    with pytest.raises(ValueError, match="holds a run already"):
        train(args(tmp_path, total_timesteps=32))
    with pytest.raises(ValueError, match=r"other arguments .*seed"):
        train(args(tmp_path, total_timesteps=32, seed=5, resume=True))


def test_progress_bar_line() -> None:
    bar = ProgressBar(1000, stream=io.StringIO())
    bar._first = 0
    assert bar.line(250, 10.0) == (
        "[######------------------]  25%  250/1,000 steps  25 steps/s  ETA 0:00:30"
    )
    assert "1,200/1,200" in bar.line(1200, 10.0)  # SB3 ends its rollout past the total


def test_the_command_line_runs(tmp_path: Path) -> None:
    command = [sys.executable, "-W", "error", "-m", "train", "--total-timesteps", "32"]
    command += ["--n-envs", "1", "--n-steps", "16", "--batch-size", "16", "--n-epochs", "1"]
    command += ["--out", str(tmp_path), "--config", *TINY]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert "trained MaskablePPO on cooperation" in done.stdout
    assert "100%" in done.stderr  # the progress bar's last line
    again = subprocess.run(command, capture_output=True, text=True, timeout=300, check=False)
    assert again.returncode == 2 and "holds a run already" in again.stderr


def test_zero_timesteps_saves_the_untrained_policy(tmp_path: Path) -> None:
    """``--total-timesteps 0`` learns nothing: the saved weights are a fresh model's of the
    same seed, and a second seed gives other weights."""
    from train.run import make_envs, make_model

    zero = args(tmp_path / "zero", module="cooperation", total_timesteps=0, seed=3)
    summary = train(zero)
    assert summary["timesteps"] == 0 and summary["episodes"] == 0
    saved = load_model(tmp_path / "zero" / "model.zip", MaskablePPO)
    fresh = make_model(zero, make_envs(zero))
    assert weights(saved) == weights(fresh)
    other = args(tmp_path / "other", module="cooperation", total_timesteps=0, seed=4)
    assert weights(make_model(other, make_envs(other))) != weights(fresh)
