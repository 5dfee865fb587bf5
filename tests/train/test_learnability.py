"""Learning works: a short MaskablePPO run on a tiny cooperation scene plays better than the same
network before training (the seed's initial weights) and than the random masked policy, on the
same 30 evaluation seeds, with non-overlapping 95 % intervals on the success rate. Training is
seeded and single-threaded, so the run is the same every time; the untrained policy is the
oracle that tells learning from a lucky initial network (the argmax of fresh weights already
beats random)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from baselines.controllers import CheckpointController
from baselines.runner import evaluate
from train.args import Args
from train.evaluate import controllers_for, scene_for, summarise
from train.run import train

pytestmark = pytest.mark.slow

CONFIG = (
    "n_robots=3",
    "n_objects=4",
    "n_max=2",
    "area_width=10.0",
    "area_height=10.0",
    "max_cycles=1500",
)
SEEDS = range(1000, 1030)  # not the seeds training played (0 + e, then onwards)


def test_a_short_run_beats_its_untrained_network_and_the_random_policy(tmp_path: Path) -> None:
    torch.set_num_threads(1)
    runs = {}
    for name, timesteps in (("trained", 2048), ("untrained", 0)):
        out = tmp_path / name
        train(
            Args(
                module="cooperation",
                config=CONFIG,
                out=str(out),
                total_timesteps=timesteps,
                seed=0,
                progress=False,
            )
        )
        runs[name] = out / "model.zip"
    learned, _, random = controllers_for(runs["trained"])
    untrained = CheckpointController(str(runs["untrained"]))
    records = evaluate([learned, untrained, random], [scene_for(runs["trained"])], SEEDS)
    rows = summarise(records, {c.name: c.name for c in (learned, untrained, random)})
    rates = {row["name"]: row["completed"] for row in rows}
    trained_low, _ = rates[learned.name].bounds()
    for other in (untrained, random):
        _, other_high = rates[other.name].bounds()
        assert trained_low > other_high, rates
