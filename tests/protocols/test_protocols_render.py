"""Renderers and the command line: golden text of hcp, per-module views, DOT, exit codes.

The golden files were generated from the code and read through by hand. After an intended
change of a script or a renderer, regenerate them with
``UPDATE_GOLDEN=1 .venv/bin/python -m pytest tests/protocols/test_protocols_render.py`` and
review the diff.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from protocols.cli import main
from protocols.graph import graph_of
from protocols.loader import load
from protocols.render import dot, mermaid, table

REPO = Path(__file__).resolve().parents[2]
GOLDEN = Path(__file__).resolve().parent / "golden"
MERMAID_FENCE = "```mermaid\n{}```\n"


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "protocols", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def _golden(name: str, actual: str) -> str:
    path = GOLDEN / name
    if os.environ.get("UPDATE_GOLDEN") == "1":
        path.write_text(actual, encoding="utf-8")
    return path.read_text(encoding="utf-8")


# -- golden text ---------------------------------------------------------------------------
def test_show_hcp_table_matches_golden():
    result = _cli("show", "hcp")
    assert (result.returncode, result.stderr) == (0, "")
    assert result.stdout == _golden("hcp_table.md", result.stdout)


def test_show_hcp_mermaid_matches_golden():
    result = _cli("show", "hcp", "--format", "mermaid")
    assert (result.returncode, result.stderr) == (0, "")
    fenced = MERMAID_FENCE.format(result.stdout)
    assert fenced == _golden("hcp_mermaid.md", fenced)


def test_renderers_in_process_match_the_cli():
    graph = graph_of(load("hcp").default)
    assert table(graph) == (GOLDEN / "hcp_table.md").read_text(encoding="utf-8")
    assert MERMAID_FENCE.format(mermaid(graph)) == (GOLDEN / "hcp_mermaid.md").read_text(
        encoding="utf-8"
    )


def _table_rows(text: str) -> list[list[str]]:
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    return [[c.strip() for c in row.strip("|").split(" | ")] for row in rows[1:]]


def test_table_of_one_module_lists_only_its_rows():
    result = _cli("show", "hcp", "--module", "cooperation")
    assert result.returncode == 0
    assert result.stdout.startswith("Rules of `hcp / cooperation`")
    rows = _table_rows(result.stdout)
    assert {row[-1] for row in rows} == {"cooperation"}
    labels = [row[0] for row in rows]
    ours = ["X10", "X11", "X12", "X22", "X23", "X15", "X16", "X21", "X17", "X18", "X19", "X20"]
    assert labels == [f"H{i}" for i in range(2, 20)] + ours
    assert "kept" not in result.stdout  # the keep lines belong to the whole protocol set


def test_table_rows_keep_the_written_state_expressions():
    rows = {row[0]: row for row in _table_rows(table(graph_of(load("hcp-literal").default)))}
    assert rows["H7"][1:5] == ["\\~AVAIL", "R-help", "enqueue help", "-"]
    assert rows["H8"][1] == "R-AVAIL"
    assert rows["H14"][1] == "\\~WAITING"
    assert rows["X6"][5] == "subarea-unfinished"
    assert rows["X13"][1:6] == [
        "HELPING",
        "C-approach-failed",
        "withdraw",
        "RETURNING",
        "subarea-unfinished",
    ]
    assert len(rows) == 33


def test_mermaid_of_one_module_has_only_the_states_its_edges_touch():
    text = mermaid(graph_of(load("hcp").default, "search"))
    declared = re.findall(r'^    state "([^"]+)" as ', text, re.M)
    assert declared == ["SEARCHING", "WAITING", "SUB-FIN", "CARRYING"]
    assert "H2" not in text and "X3" not in text


def _check_dot(text: str) -> None:
    lines = text.splitlines()
    assert re.fullmatch(r'digraph "[^"]+" \{', lines[0]), lines[0]
    assert lines[-1] == "}" and text.endswith("}\n")
    body = lines[1:-1]
    assert all(line.startswith("    ") and line.endswith(";") for line in body), body
    declared = {"start"} | {
        m.group(1) for line in body if (m := re.fullmatch(r'    "([^"]+)"( \[[^\]]*\])?;', line))
    }
    edges = [
        re.fullmatch(r'    (start|"[^"]+") -> "([^"]+)"( \[label="(?:[^"\\]|\\.)*"\])?;', line)
        for line in body
        if " -> " in line
    ]
    assert edges and all(edges), body
    for edge in edges:
        assert edge is not None
        assert edge.group(1).strip('"') in declared and edge.group(2) in declared, edge.group(0)


@pytest.mark.parametrize("script", ["hcp", "hcp-literal", "hcp-no-deadlock-handling"])
@pytest.mark.parametrize("module", [None, "search", "motion", "cooperation"])
def test_dot_is_well_formed(script: str, module: str | None):
    ps = load(script).default
    text = dot(graph_of(ps, module))
    _check_dot(text)
    if module is None:
        for state in ps.states:
            assert f'    "{state}"' in text


def test_dot_of_hcp_through_the_cli():
    result = _cli("show", "hcp", "--format", "dot")
    assert result.returncode == 0
    assert result.stdout.startswith('digraph "hcp" {\n')
    _check_dot(result.stdout)
    assert (
        '"BLOCKED" -> "WAITING" [label="H15: R-notblocked / - [no-offer-out]\\nH17:'
        in result.stdout
    )


# -- the command line ----------------------------------------------------------------------
def test_check_hcp_exits_0():
    result = _cli("check", "hcp")
    assert (result.returncode, result.stderr) == (0, "")
    assert result.stdout == (
        "hcp: protocol set hcp: ok (3 module sets search, motion, cooperation; "
        "67 rules after expansion; 12 states)\n"
    )


BAD = {
    "duplicate": (
        "(A, D-go, -, B)",
        7,
        3,
        "r3 and r1 ({path}:5:3) both handle (A, D-go)",
    ),
    "unknown-state": ("(A, R-ping, -, C)", 7, 22, "unknown state C; declared states: A, B"),
    "unreachable": (None, 1, 14, "p: state C is unreachable from the initial state A"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_check_bad_script_exits_1_with_a_located_message(tmp_path: Path, case: str):
    rule, line, column, fragment = BAD[case]
    states = "states A, B, C" if rule is None else "states A, B"
    extra = "  r3: (C, R-ping, -, A)\n" if rule is None else f"  r3: {rule}\n"
    text = (
        f"{states}\ninitial A\nsend S-ping to others\n"
        "moduleset m for core raises D-go, R-ping {\n"
        "  r1: (A, D-go, S-ping, B)\n  r2: (B, R-ping, -, A)\n"
        f"{extra}}}\nprotocol p = m\n"
    )
    path = tmp_path / "bad.ost"
    path.write_text(text, encoding="utf-8")
    result = _cli("check", str(path))
    assert result.returncode == 1
    assert result.stdout == ""
    (error,) = result.stderr.splitlines()
    assert error.startswith(f"{path}:{line}:{column}: "), error
    assert fragment.format(path=path) in error


def test_check_syntax_error_exits_1(tmp_path: Path):
    path = tmp_path / "broken.ost"
    path.write_text("states A\ninitial\n", encoding="utf-8")
    result = _cli("check", str(path))
    assert result.returncode == 1
    assert result.stderr.startswith(f"{path}:2:1: unexpected end of file; expected a name")


def test_show_unknown_module_exits_2():
    result = _cli("show", "hcp", "--module", "vision")
    assert result.returncode == 2
    assert result.stdout == ""
    assert result.stderr == "unknown module 'vision'; hcp has search, motion, cooperation\n"


def test_show_unknown_protocol_exits_2(capsys: pytest.CaptureFixture[str]):
    assert main(["show", "hcp", "--protocol", "ccp"]) == 2
    assert "unknown protocol set 'ccp'; hcp has hcp" in capsys.readouterr().err


def test_unknown_script_exits_1(capsys: pytest.CaptureFixture[str]):
    assert main(["check", "nonesuch"]) == 1
    assert "unknown script 'nonesuch'" in capsys.readouterr().err


def test_show_a_script_given_by_path(capsys: pytest.CaptureFixture[str]):
    path = REPO / "protocols" / "scripts" / "hcp-literal.ost"
    assert main(["show", str(path), "--format", "mermaid", "--module", "search"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("stateDiagram-v2\n") and "SEARCHING --> WAITING: H1:" in out


def test_a_re_entry_draws_a_self_loop_and_a_stay_no_edge(tmp_path: Path):
    path = tmp_path / "loop.ost"
    path.write_text(
        "states A, B\ninitial A\nterminal B\nmoduleset m for core raises D-go, D-stay {\n"
        "  s1: (A, D-stay, -, A)\n  s2: (A, D-go, -, B)\n  s3: (B, D-stay, -, -)\n}\n"
        "protocol p = m\n",
        encoding="utf-8",
    )
    graph = graph_of(load(path).default)
    # s1 names its own state (re-enters A); s3 stays (-)
    assert [(e.source, e.target, e.labels) for e in graph.edges] == [
        ("A", "A", ("s1: D-stay / -",)),
        ("A", "B", ("s2: D-go / -",)),
    ]
    assert graph.terminal == ("B",)
    text = mermaid(graph)
    assert text.endswith("    A --> A: s1: D-stay / -\n    A --> B: s2: D-go / -\n    B --> [*]\n")
    assert '"A" -> "A"' in dot(graph)
    assert '"B" [peripheries=2];' in dot(graph)
    assert len(graph.rows) == 3  # the table still lists every rule
