"""The README's reference blocks, generated from the code: the config table (from
``OSTConfig``'s field docstrings), the extras (from pyproject.toml) and every CLI's options
(from its argparse ``--help``; the train commands need the ``train`` extra).
``docs/sync_readme.py`` writes them; tests/test_readme.py checks.
"""

from __future__ import annotations

import ast
import contextlib
import dataclasses
import io
import os
import re
import sys
import tomllib
from collections.abc import Callable
from pathlib import Path

from ost_env.config import OSTConfig

ROOT = Path(__file__).resolve().parent.parent

EXTRAS = {
    "dev": "the tests and linters: pytest, pytest-xdist (`-n auto`: the suite on every core), "
    "hypothesis, ruff, mypy",
    "train": "training learned modules (`python -m train`, `python -m train.evaluate`, "
    "docs/learning.md): stable-baselines3, sb3-contrib (MaskablePPO), torch, tensorboard",
    "bench": "the benchmark's peers and plot (`python -m benchmarks.speed --peers --plot`): "
    "lbforaging, rware, mpe2, matplotlib",
    "cluster": "`ost-bench run --backend ray`: Ray core",
    "clients": "the client tier (`.ci/clients main`, tests/clients): SuperSuit, TorchRL, "
    "Tianshou at the versions tested",
    "clients-legacy": "the client tier's second venv (`.ci/clients legacy`): AgileRL, RLlib, "
    "whose pins exclude TorchRL's",
}
"""What each extra is for: every extra of pyproject.toml must be described here."""

DEFAULTS = {"n_objects": "8", "n_max": "3", "wait_timeout": "None", "blocked_timeout": "None"}
"""Defaults the dataclass stores as a sentinel (None until filled): the effective value."""

TYPES = {"learned_modules": "Sequence[str] | Mapping[str, Sequence[int]]"}
"""Fields annotated ``Any`` because the config normalises what they accept: what a user passes."""


def field_docs() -> dict[str, tuple[str, str]]:
    """Field name -> (annotation, docstring), from OSTConfig's source."""
    tree = ast.parse((ROOT / "ost_env" / "config.py").read_text(encoding="utf-8"))
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "OSTConfig")
    out: dict[str, tuple[str, str]] = {}
    body = cls.body
    for node, after in zip(body, [*body[1:], None], strict=True):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            doc = ""
            if isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant):
                doc = " ".join(str(after.value.value).split())
            out[node.target.id] = (ast.unparse(node.annotation), doc)
    return out


def _unit(doc: str) -> str:
    found = re.search(r"\((m/s|m|s)\)", doc)
    if found:
        return found[1]
    if doc.startswith("Seconds"):
        return "s"
    if re.match(r"Ticks\b", doc):
        return "ticks"
    return ""


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def config_table() -> str:
    docs = field_docs()
    rows = ["| field | type | default | unit | meaning |", "|---|---|---|---|---|"]
    for f in dataclasses.fields(OSTConfig):
        if f.name == "extra":
            continue
        kind, doc = docs[f.name]
        kind = TYPES.get(f.name, kind)
        if not doc:
            raise ValueError(f"OSTConfig.{f.name} has no docstring: document it in config.py")
        if f.name in DEFAULTS:
            default = DEFAULTS[f.name]
        elif f.default is not dataclasses.MISSING:
            default = repr(f.default)
        else:
            default = repr(f.default_factory())  # type: ignore[misc]
        rows.append(
            f"| `{f.name}` | `{_cell(kind)}` | `{_cell(default)}` | {_unit(doc)} | {_cell(doc)} |"
        )
    return "\n".join(rows) + "\n"


def extras_table() -> str:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    extras: dict[str, list[str]] = project["optional-dependencies"]
    missing = sorted(set(extras) - set(EXTRAS))
    if missing:
        raise ValueError(f"extras {missing} have no description in docs/readme_reference.py")
    rows = ["| extra | for | requires |", "|---|---|---|"]
    for name, requires in extras.items():
        rows.append(f"| `{name}` | {EXTRAS[name]} | {', '.join(f'`{r}`' for r in requires)} |")
    return "\n".join(rows) + "\n"


def _help(title: str, main: Callable[[list[str]], object], argv: list[str]) -> str:
    """What ``main(argv + ["--help"])`` prints, at a fixed width, named as ``title`` where
    its parser takes its name from the command line."""
    out = io.StringIO()
    old, program = os.environ.get("COLUMNS"), sys.argv[0]
    os.environ["COLUMNS"] = "100"
    sys.argv[0] = title.split(" ", 3)[-1] if argv else title
    try:
        with contextlib.redirect_stdout(out), contextlib.suppress(SystemExit):
            main([*argv, "--help"])
    finally:
        sys.argv[0] = program
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old
    return out.getvalue()


def cli_help() -> str:
    from baselines.bench.cli import main as bench
    from baselines.episode import main as episode
    from benchmarks.speed import main as speed
    from benchmarks.stall_grid import main as stall_grid
    from protocols.cli import main as protocols
    from train.__main__ import main as train  # imports torch: the train extra
    from train.evaluate import main as evaluate

    parts = []
    for title, main, argv in (
        ("python -m baselines.episode", episode, []),
        ("python -m protocols", protocols, []),
        ("python -m protocols check", protocols, ["check"]),
        ("python -m protocols show", protocols, ["show"]),
        ("python -m protocols verify", protocols, ["verify"]),
        ("python -m benchmarks.speed", speed, []),
        ("python -m benchmarks.stall_grid", stall_grid, []),
        ("ost-bench", bench, []),
        ("ost-bench run", bench, ["run"]),
        ("ost-bench report", bench, ["report"]),
        ("python -m train", train, []),
        ("python -m train.evaluate", evaluate, []),
    ):
        text = _help(title, main, argv)
        if "usage:" not in text:
            raise ValueError(f"{title} --help printed no usage")
        parts.append(f"`{title} --help`:\n\n```\n{text.rstrip()}\n```\n")
    return "\n".join(parts)
