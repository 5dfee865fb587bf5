"""The generated blocks of a Markdown file: ``<!-- BEGIN generated: NAME -->`` ... ``<!-- END
generated: NAME -->``, each rewritten whole by the sync scripts beside this file."""

from __future__ import annotations

import re


def replaced(text: str, blocks: dict[str, str], where: str) -> str:
    """``text`` with each block NAME of ``blocks`` holding ``blocks[NAME]``; a block the text
    lacks is an error naming ``where`` (the file)."""
    for name, body in blocks.items():
        pattern = re.compile(
            rf"(<!-- BEGIN generated: {re.escape(name)} -->\n).*?(<!-- END generated: "
            rf"{re.escape(name)} -->)",
            re.S,
        )
        if not pattern.search(text):
            raise ValueError(f"{where} has no generated block {name!r}")
        text = pattern.sub(lambda m, body=body: m.group(1) + body + m.group(2), text)
    return text
