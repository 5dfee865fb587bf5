"""docs/learning.md: its code runs, and its command is the one the example's test runs."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
import torch

from train.args import parse_args

ROOT = Path(__file__).resolve().parents[2]
TEXT = (ROOT / "docs" / "learning.md").read_text(encoding="utf-8")
BLOCKS = re.findall(r"```python\n(.*?)\n```", TEXT, re.S)


def test_there_are_two_python_examples():
    assert len(BLOCKS) == 2


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_python_example_runs(index):
    torch.set_num_threads(1)
    namespace: dict = {}
    exec(compile(BLOCKS[index], f"docs/learning.md[{index}]", "exec"), namespace)
    model = namespace["model"]
    assert model.num_timesteps >= 32


def test_the_documented_commands_parse_and_the_output_is_the_programs():
    (block,) = re.findall(r"```bash\n(.*?)\n```", TEXT, re.S)
    train_line, evaluate_line = block.splitlines()
    prefix = ".venv/bin/python -m "
    assert train_line.startswith(prefix + "train ") and evaluate_line.startswith(prefix)
    args = parse_args(shlex.split(train_line)[3:])
    assert args.module == "cooperation" and args.env["n_robots"] == 3
    assert evaluate_line == prefix + "train.evaluate runs/coop --seeds 0-9"
    # the quoted line is the one train() prints, the table the one train.evaluate writes
    assert re.search(r"trained MaskablePPO on cooperation \(robots all\): [\d,]+ timesteps", TEXT)
    assert "| controller | completed | completion ticks, IQM [95 % CI] |" in TEXT
