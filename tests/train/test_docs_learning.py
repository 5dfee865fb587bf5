"""docs/learning.md: its code runs, and its command is the one the example's test runs."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import torch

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


def test_the_documented_command_and_output():
    (command,) = re.findall(r"```bash\n(.*?)\n```", TEXT, re.S)
    assert (
        command == ".venv/bin/python -m train.ppo_module --module cooperation --total-timesteps 512"
    )
    assert "trained MaskablePPO on module cooperation: 512 slot-steps (8 slots)" in TEXT
