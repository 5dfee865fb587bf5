"""Every client snippet in the README's "Works with" runs as printed, in its group's venv, and
prints what its last comment says. ``.ci/clients`` names the group (``OST_CLIENT_GROUP``); the
other group's snippets are skipped there, and all of them outside the tier."""

from __future__ import annotations

import importlib
import os
import re
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
WORKS_WITH = (
    (ROOT / "README.md")
    .read_text(encoding="utf-8")
    .split("\n### Works with\n", 1)[1]
    .split("\n## ", 1)[0]
)
SNIPPET = r"```python\n# (main|legacy) group: ([^\n(]+?) \(.*?\n(.*?)```"
ROUTES = re.findall(SNIPPET, WORKS_WITH, re.S)

pytestmark = [
    pytest.mark.clients,
    # the clients' own notices, which the snippets say they print: TorchRL's about the PettingZoo
    # version it was tested with, SB3's VecMonitor that cannot read render_mode through
    # SuperSuit's ConcatVecEnv, and RLlib's when a second algorithm in one process registers
    # its env wrapper again (tests/clients/test_rllib.py builds one first)
    pytest.mark.filterwarnings("ignore:PettingZoo in TorchRL is tested using version"),
    pytest.mark.filterwarnings("ignore:The `render_mode` attribute is not defined"),
    pytest.mark.filterwarnings(
        "ignore:.*Overriding environment rllib-multi-agent-env-v0 already in registry"
    ),
]


def test_the_readme_has_a_snippet_for_every_route() -> None:
    names = [name for _, name, _ in ROUTES]
    assert names == [
        "stable-baselines3 via SuperSuit",
        "stable-baselines3 via the project's adapter",
        "TorchRL",
        "Tianshou",
        "AgileRL",
        "RLlib",
    ]


@pytest.mark.parametrize(("group", "name", "code"), ROUTES, ids=[r[1] for r in ROUTES])
def test_the_snippet_runs_and_prints_what_it_says(
    group: str, name: str, code: str, capsys: pytest.CaptureFixture[str]
) -> None:
    if os.environ.get("OST_CLIENT_GROUP") != group:
        pytest.skip(f"the {group} group's venv (.ci/clients {group})")
    if name == "AgileRL":
        # importing AgileRL warns of deprecations in AgileRL and what it imports (wandb,
        # opentelemetry): their notices, and only while it is imported
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            importlib.import_module("agilerl.algorithms.ippo")
            importlib.import_module("agilerl.vector.pz_async_vec_env")
    expected = code.rstrip().splitlines()[-1].rsplit("# ", 1)[1]
    exec(compile(code, f"README: {name}", "exec"), {"__name__": "readme_snippet"})
    printed = capsys.readouterr().out.splitlines()
    assert printed and printed[-1] == expected, printed[-3:]
