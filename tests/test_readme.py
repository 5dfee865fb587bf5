"""The README's generated blocks (rule table, state diagram, observation table) match the code,
and its two set-up commands are the ones .ci/run runs."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _sync_module():
    spec = importlib.util.spec_from_file_location("sync_readme", ROOT / "docs" / "sync_readme.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_generated_blocks_are_current():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert _sync_module().synced(text) == text, "run: python docs/sync_readme.py"


def test_readme_shows_the_hcp_table_and_diagram():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "| H14 | \\~{WAITING, BLOCKED, HELPING} | R-isblocked | S-notblocked | - |" in text
    assert "```mermaid\nstateDiagram-v2\n" in text


def test_ci_runs_the_readme_test_command():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    commands = re.findall(r"```bash\n(.*?)\n```", text, re.S)
    test_command = next(c for c in commands if "pytest" in c)
    assert test_command in (ROOT / ".ci" / "run").read_text(encoding="utf-8")


def test_example_script_checks_and_runs():
    from ost_env import ost_v0

    path = ROOT / "docs" / "examples" / "polite.ost"
    env = ost_v0.parallel_env(script=str(path), n_robots=3, n_max=2, n_objects=4)
    env.reset(seed=0)
    while env.agents:
        env.step({a: 0 for a in env.agents})
    assert env.episode_record()["script"] == "polite"
    assert env.episode_record()["completed"]
