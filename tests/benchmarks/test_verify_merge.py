"""``benchmarks.verify_merge``: one results file takes the scenes others hold."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks import verify_merge
from protocols import load
from protocols.verify.results import read
from protocols.verify.run import verify

S1, S2, S3 = [(0, 1), (0, 2)], [(0, 2), (1, 1)], [(1, 2), (1, 2)]  # N = 2, M = 2


def _file(path: Path, scenes, limit=5_000_000, timed=None) -> Path:  # type: ignore[no-untyped-def]
    verify(load("hcp"), 2, 2, 2, scene_list=scenes, results=path, limit=limit, timed=timed)
    return path


def test_a_file_takes_the_scenes_it_lacks_and_the_finished_for_its_unfinished(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    into = _file(tmp_path / "a.jsonl", [S2, S1])
    stopped = _file(tmp_path / "b.jsonl", [S3], limit=100)  # unfinished
    _, a = read(into)
    _, b = read(stopped)
    assert not any(r.truncated for r in a.values()) and all(r.truncated for r in b.values())
    assert verify_merge.main([str(into), str(stopped)]) == 0
    _, held = read(into)
    (s3,) = set(held) - set(a)
    assert held[s3].truncated and list(held) == sorted(held)  # in name order
    assert capsys.readouterr().out.splitlines() == [f"added: {s3}", f"1 scenes added to {into}"]
    whole = _file(tmp_path / "c.jsonl", [S3, S1])
    _, c = read(whole)
    assert verify_merge.main([str(into), str(stopped), str(whole)]) == 0
    _, held = read(into)
    assert held[s3] == c[s3] and not held[s3].truncated  # the finished one, from c
    assert held == a | {s3: c[s3]}
    # a finished scene stays as it is; an unfinished one does not replace it
    assert verify_merge.main([str(into), str(stopped)]) == 0
    assert read(into)[1] == held
    assert "0 scenes added" in capsys.readouterr().out


def test_results_that_disagree_or_of_another_setting_are_refused_and_nothing_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    into = _file(tmp_path / "a.jsonl", [S1, S2])
    before = into.read_bytes()
    other = _file(tmp_path / "b.jsonl", [S2, S3])
    lines = other.read_text().splitlines()
    changed = [json.loads(x) for x in lines[1:]]
    for x in changed:
        x["states"] += 1
    other.write_text("\n".join([lines[0], *(json.dumps(x) for x in changed)]) + "\n")
    assert verify_merge.main([str(into), str(other)]) == 2
    assert "states" in capsys.readouterr().err and into.read_bytes() == before
    timed = _file(tmp_path / "t.jsonl", [S3], timed={})
    assert verify_merge.main([str(into), str(timed)]) == 2
    err = capsys.readouterr().err
    assert "of another setting" in err and "timed" in err and into.read_bytes() == before
    assert verify_merge.main([str(tmp_path / "none.jsonl"), str(timed)]) == 2
    assert "none.jsonl" in capsys.readouterr().err
