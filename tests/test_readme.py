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


def _section(title: str) -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return text.split(f"\n{title}\n", 1)[1].split("\n## ", 1)[0]


def test_config_table_has_every_field_with_its_meaning():
    from dataclasses import fields

    from ost_env import OSTConfig

    table = _section("## Configuration")
    for f in fields(OSTConfig):
        if f.name != "extra":
            row = next(line for line in table.splitlines() if line.startswith(f"| `{f.name}` |"))
            assert row.count(" | ") >= 4 and not row.endswith("|  |"), row
    assert "| `speed` | `float` | `1.0` | m/s |" in table


def test_scene_example_runs_and_prints_what_it_says(capsys):
    block = re.search(r"```python\n(.*?)```", _section("### Explicit scenes"), re.S)[1]
    exec(compile(block, "README scene example", "exec"), {})
    rects, positions = capsys.readouterr().out.splitlines()
    assert rects.startswith("[[0.0, 0.0, 10.0, 10.0], [10.0, 0.0, 20.0, 10.0]")
    assert positions.startswith("[[0.5, 1.25], [10.5, 1.25], [0.5, 11.25]")


def test_every_extra_and_cli_is_in_the_readme():
    import tomllib

    extras = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    table = _section("### Extras")
    for name in extras["optional-dependencies"]:
        assert f"| `{name}` |" in table
    cli = _section("## Command-line options")
    commands = (
        *("baselines.episode", "protocols check", "protocols show", "protocols verify"),
        *("benchmarks.speed", "benchmarks.stall_grid", "train", "train.evaluate"),
    )
    for command in commands:
        assert f"usage: python -m {command} " in cli
    assert "usage: ost-bench run " in cli and "usage: ost-bench report " in cli


def test_ci_runs_both_client_groups_as_the_readme_says():
    run = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    works_with = _section("### Works with")
    assert "`.ci/run` runs both after the default suite" in works_with
    lines = [line.strip() for line in run.splitlines()]
    # after the test command (set -e: a failing suite stops CI before the client tier)
    suite = next(i for i, line in enumerate(lines) if "-m pytest" in line)
    assert lines.index("bash .ci/clients main") > suite
    assert lines.index("bash .ci/clients legacy") > suite


def test_ci_runs_the_slow_tests_after_the_default_run():
    lines = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    suite = next(i for i, line in enumerate(lines) if "-m pytest" in line)
    assert ".venv/bin/python -m pytest -m slow -n auto" in lines[suite + 1 :]
    assert "`.ci/run` runs them after the default run" in " ".join(
        (ROOT / "README.md").read_text(encoding="utf-8").split()
    )


def test_every_section_the_readme_points_to_is_there():
    """A reference "(below, "Title")" or "see "Title"" names a heading of the README; one
    "(docs/NAME.md, "Title")" a heading of that file (sections move; their references must
    follow)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")

    def headings(doc: str) -> set[str]:  # outside code blocks, whose comments start with #
        prose = re.sub(r"^```.*?^```", "", doc, flags=re.S | re.M)
        return {m[1] for m in re.finditer(r"^#+ (.+)$", prose, re.M)}

    flat = " ".join(text.split())  # a reference may break across lines
    own = re.findall(r'(?:\((?:below|above), |see )"([^"]+)"', flat)
    elsewhere = re.findall(r'\((docs/[\w./-]+\.md), "([^"]+)"\)', flat)
    assert own and elsewhere
    missing = [t for t in own if t not in headings(text)]
    missing += [
        f"{path}: {t}"
        for path, t in elsewhere
        if t not in headings((ROOT / path).read_text(encoding="utf-8"))
    ]
    assert not missing, missing
