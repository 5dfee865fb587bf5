"""benchmarks.verify_scenes: a results file's scenes of one size grouped by the objects' n."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks import verify_scenes
from protocols import load
from protocols.verify.run import verify

DOCS = Path(__file__).resolve().parents[2] / "docs"


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip("|").split("|")]


def test_groups_count_the_clean_scenes_and_name_the_others(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    part = [[(0, 1), (1, 1)], [(0, 2), (0, 2)], [(0, 2), (1, 2)]]  # the last two deadlock
    verify(load("hcp-no-deadlock-handling"), 2, 2, 2, scene_list=part, results=path)
    stored = {json.loads(x)["scene"]: json.loads(x) for x in path.read_text().splitlines()[1:]}
    lines = verify_scenes.table(path, 2, 2)
    rows = {r[0]: r for r in map(_cells, lines[2:5])}
    # N = 2, two objects, n <= 2: (1, 1) in 3 placements, (1, 2) in 4, (2, 2) in 3
    assert [rows[k][1:3] for k in ("1, 1", "1, 2", "2, 2")] == [["3", "1"], ["4", "0"], ["3", "0"]]
    one = stored["N=2; o0: n=1 in subarea 0, o1: n=1 in subarea 1"]["states"]
    assert rows["1, 1"][3:5] == [f"{one:,} to {one:,}", f"{one:,}"]
    assert rows["2, 2"][3:] == ["", "", ""]
    assert _cells(lines[5])[:3] == ["all", "10", "1"]
    assert lines[-1] == (
        "Held (hcp-no-deadlock-handling, N = 2, untimed), unfinished or failing: "
        "N=2; o0: n=2 in subarea 0, o1: n=2 in subarea 0; "
        "N=2; o0: n=2 in subarea 0, o1: n=2 in subarea 1."
    )


def test_a_file_of_another_version_of_the_script_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "results.jsonl"
    verify(load("hcp"), 2, 1, 2, results=path)
    lines = path.read_text().splitlines()
    head = json.loads(lines[0]) | {"script_sha256": "0" * 64}
    path.write_text("\n".join([json.dumps(head), *lines[1:]]) + "\n")
    assert verify_scenes.main([str(path), "--objects", "1", "--n-max", "2"]) == 2
    assert "another version of hcp" in capsys.readouterr().err


def _blocks(header: str) -> list[list[str]]:
    """Each table of docs/verification.md that starts with ``header``, its lines."""
    text = (DOCS / "verification.md").read_text(encoding="utf-8").splitlines()
    starts = [i for i, line in enumerate(text) if line == header]
    return [text[i : text.index("", i)] for i in starts]


def test_the_docs_tables_of_untimed_n3_are_the_results_kept_in_docs() -> None:
    kept = DOCS / "verify" / "results" / "hcp-untimed-N3.jsonl"
    made = [verify_scenes.table(kept, m, 3) for m in (2, 3)]  # M = 2, then M = 3
    header = made[0][0]
    assert _blocks(header) == [lines[: lines.index("")] for lines in made]
    assert [lines[-1] for lines in made] == [
        "Held (hcp, N = 3, untimed), unfinished or failing: none."
    ] * 2
    # every scene of M = 2 with two objects of n >= 2 is held, in the first table of them
    # (tests/test_sync_results.py checks every generated table against the file)
    each = verify_scenes.each(kept, 2, 3, [(2, 2), (2, 3), (3, 3)])
    assert _blocks(each[0])[0] == each[: each.index("")]
    assert len(each) == 2 + 21 + 2 and each[-1].endswith("not held: 0.")


def test_each_lists_the_scenes_held_of_the_groups_asked(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    part = [[(0, 1), (1, 1)], [(0, 2), (0, 2)], [(1, 2), (1, 2)]]  # the last two deadlock
    verify(load("hcp-no-deadlock-handling"), 2, 2, 2, scene_list=part, results=path)
    stored = {json.loads(x)["scene"]: json.loads(x) for x in path.read_text().splitlines()[1:]}
    lines = verify_scenes.each(path, 2, 2, [(2, 2)])
    rows = [_cells(line) for line in lines[2:-2]]
    # the group (2, 2) has 3 scenes: 0:2,0:2, 0:2,1:2 (not held) and 1:2,1:2
    assert [r[0] for r in rows] == ["`0:2,0:2`", "`1:2,1:2`"]
    first = stored["N=2; o0: n=2 in subarea 0, o1: n=2 in subarea 0"]
    assert rows[0][1:4] == [f"{first['states']:,}", str(first["depth"]), "yes"]
    assert "deadlock" in rows[0][4] and rows[1][4] != "none"
    assert lines[-1] == "Of these groups (hcp-no-deadlock-handling, N = 2, untimed), not held: 1."
    with pytest.raises(ValueError, match="the groups are 1,1, 1,2, 2,2"):
        verify_scenes.each(path, 2, 2, [(1, 3)])


@pytest.mark.parametrize(
    ("timed", "said"),
    [(None, "untimed"), ({}, "timed"), ({"any_timing": True}, "any timing")],
)
def test_the_closing_line_names_the_files_mode(tmp_path: Path, timed, said) -> None:
    path = tmp_path / "results.jsonl"
    verify(load("hcp"), 2, 1, 1, results=path, timed=timed)
    assert (
        verify_scenes.table(path, 1, 1)[-1]
        == f"Held (hcp, N = 2, {said}), unfinished or failing: none."
    )


def test_the_command_line_lists_each_scene_and_names_a_bad_group(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "results.jsonl"
    verify(load("hcp"), 2, 1, 2, results=path)
    assert verify_scenes.main([str(path), "--objects", "1", "--n-max", "2", "--each", "2"]) == 0
    listed = capsys.readouterr().out.splitlines()
    assert [line.split(" | ")[0] for line in listed[2:4]] == ["| `0:2`", "| `1:2`"]
    assert verify_scenes.main([str(path), "--objects", "1", "--n-max", "2", "--each", "2,x"]) == 2
    assert "--each '2,x': give the objects' n, comma-separated" in capsys.readouterr().err
