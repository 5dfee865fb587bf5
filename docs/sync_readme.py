"""Rewrite the generated blocks of README.md from the code: ``python docs/sync_readme.py``.

``tests/test_readme.py`` fails when the README and the code disagree.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # readme_reference, beside this file

from generated_blocks import replaced
from readme_reference import cli_help, config_table, extras_table

from ost_env.atomic import write_text
from ost_env.observation import robot_layout
from protocols.graph import graph_of
from protocols.loader import load
from protocols.render import mermaid, table

README = Path(__file__).resolve().parent.parent / "README.md"
EXAMPLE = Path(__file__).resolve().parent / "examples" / "polite.ost"


def blocks() -> dict[str, str]:
    hcp = load("hcp").default
    graph = graph_of(hcp)
    return {
        "hcp-table": table(graph),
        "hcp-mermaid": f"```mermaid\n{mermaid(graph)}```\n",
        "observation-table": robot_layout(tuple(s.name for s in hcp.states)).markdown(),
        "example-script": "```\n" + EXAMPLE.read_text(encoding="utf-8") + "```\n",
        "config-table": config_table(),
        "extras-table": extras_table(),
        "cli-help": cli_help(),
    }


def synced(text: str) -> str:
    return replaced(text, blocks(), "README.md")


def main() -> int:
    text = README.read_text(encoding="utf-8")
    new = synced(text)
    if new != text:
        write_text(README, new)
        print("README.md updated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
