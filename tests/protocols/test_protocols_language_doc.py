"""The README's "The script language" section lists every declaration of the grammar, and
each of its examples is valid script text."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from protocols.loader import shipped_dir
from protocols.parser import parse

ROOT = Path(__file__).resolve().parents[2]
ROW = re.compile(r"^\| `(?P<form>.+?)` \| `(?P<example>.+?)` \| (?P<meaning>.+) \|$")


def _rows() -> list[tuple[str, str]]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## The script language\n", 1)[1].split("\n## ", 1)[0]
    found = [ROW.match(line) for line in section.splitlines() if line.startswith("| `")]
    return [(m["form"].replace("\\|", "|"), m["example"].replace("\\|", "|")) for m in found if m]


def test_every_declaration_of_the_grammar_has_a_row() -> None:
    grammar = (shipped_dir().parent / "grammar.lark").read_text(encoding="utf-8")
    keywords = {m[1].strip('"') for m in re.finditer(r"^\w+_decl: (\S+)", grammar, re.M)}
    keywords = keywords - {"KEEP"} | {"keep", "drop"}  # fate_decl: KEEP ... | DROP ...
    forms = {form.split()[0] for form, _ in _rows()}
    assert keywords <= forms, keywords - forms
    # and the two forms that start with no keyword: a rule and a comment
    assert {"[LABEL:]", "#"} <= forms


@pytest.mark.parametrize(("form", "example"), _rows(), ids=lambda v: v.split()[0])
def test_each_example_parses_as_its_declaration(form: str, example: str) -> None:
    keyword = form.split()[0]
    if keyword == "[LABEL:]":  # a rule lives in a module set's braces
        syntax = parse("moduleset m for search raises C-delivered {\n" + example + "\n}\n")
        (rule,) = syntax.modulesets[0].rules
        assert rule.label and rule.guard
        return
    syntax = parse(example + "\n")
    if keyword == "#":
        assert syntax == parse("")
        return
    field = {
        "script": "name", "include": "includes", "states": "states", "initial": "initial",
        "terminal": "terminal", "set": "sets", "send": "sends", "decision": "decisions",
        "keep": "fates", "drop": "fates", "moduleset": "modulesets", "protocol": "protocols",
        "robots": "robots", "command": "emits", "on": "emits", "behaviour": "behaviours",
    }[keyword]  # fmt: skip
    if keyword == "decision" and "sends" in example:
        field = "emits"
    assert getattr(syntax, field), (keyword, syntax)
