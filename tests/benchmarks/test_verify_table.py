"""benchmarks.verify_table: --only picks one script's rows (by shipped name or fixture stem)."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks import verify_table


def _rows(capsys: pytest.CaptureFixture[str], *argv: str) -> list[list[str]]:
    assert verify_table.main(list(argv)) == 0
    lines = capsys.readouterr().out.splitlines()[2:]
    return [[c.strip() for c in line.strip("|").split("|")] for line in lines]


def test_only_a_shipped_name_runs_that_script_alone(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _rows(capsys, "--only", "hcp-literal", "--mode", "timed")
    assert [r[:5] for r in rows] == [["`hcp-literal`", "timed", "2", "2", "2"]]
    assert rows[0][5] == "10,362" and rows[0][8].startswith("completion, progress")


def test_size_picks_the_rows_of_those_sizes(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _rows(capsys, "--only", "hcp", "--mode", "timed", "--size", "1,2,1", "--size", "2,1,2")
    assert [r[2:5] for r in rows] == [["1", "2", "1"], ["2", "1", "2"]]  # in the table's order
    assert all(r[8] == "ok" for r in rows)
    with pytest.raises(SystemExit):
        verify_table.main(["--size", "2,2"])
    assert "a size is N,M,K" in capsys.readouterr().err


def test_only_a_fixture_stem_runs_that_fixture(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _rows(capsys, "--only", "hcp-wait-from-entry")
    assert [r[1] for r in rows] == ["timed", "any timing"]
    assert all("hcp-wait-from-entry.ost" in r[0] for r in rows)
    assert all(r[8].startswith("early-blocked") for r in rows)


def test_a_row_past_the_state_limit_says_how_deep_it_was_explored_whole(
    capsys: pytest.CaptureFixture[str],
) -> None:
    rows = _rows(capsys, "--only", "hcp-literal", "--mode", "timed", "--max-states", "300")
    assert rows[0][5] == "3,011"  # every scene stopped just past 300 states
    assert rows[0][8] == (
        "INCOMPLETE: 10 of 10 scenes passed the state limit, each explored whole to depth 6 or more"
    )


def test_a_finding_in_an_unfinished_scene_is_not_credited_to_the_finished_ones(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # hcp-no-deadlock-handling at N = 2, M = 2 stopped at 300 states a scene: the 3 scenes that
    # finish (both objects n = 1) are clean; the deadlock is in a stopped one (two n = 2)
    rows = _rows(
        capsys, "--only", "hcp-no-deadlock-handling", "--mode", "untimed", "--max-states", "300"
    )
    assert rows[0][8] == (
        "INCOMPLETE: 7 of 10 scenes passed the state limit, each explored whole to depth 14 or "
        "more; found: deadlock"
    )


def test_progress_reports_each_scene_on_stderr_and_leaves_the_table_alone(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert (
        verify_table.main(["--only", "hcp", "--mode", "timed", "--size", "2,1,2", "--progress"])
        == 0
    )
    out, err = capsys.readouterr()
    rows = [line for line in out.splitlines() if line.startswith("| `")]
    assert len(rows) == 1 and "| 1,352 |" in rows[0]
    scenes = [line for line in err.splitlines() if line.startswith("N=2;")]
    # N = 2, one object, n <= 2: in subarea 0 or 1 (the renaming keeps both), n = 1 or 2
    assert len(scenes) == 4 and all(line.endswith(": ok") for line in scenes)
    assert sum(int(line.split(": ")[-2].split()[0]) for line in scenes) == 1_352


def test_results_keep_each_case_and_a_rerun_takes_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["--only", "hcp", "--mode", "timed", "--size", "2,1,2", "--size", "2,2,2"]
    assert verify_table.main([*args, "--results", str(tmp_path)]) == 0
    first = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| `")]
    # one file per script, mode and N: both sizes share it (and its lock)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "hcp-timed-N2.jsonl",
        "hcp-timed-N2.jsonl.lock",
    ]
    only = tmp_path / "hcp-timed-N2.jsonl"
    assert len(only.read_text().splitlines()) == 1 + 4 + 10  # header, M = 1's and M = 2's
    assert verify_table.main([*args, "--results", str(tmp_path), "--progress"]) == 0
    out, err = capsys.readouterr()
    again = [line for line in out.splitlines() if line.startswith("| `")]
    assert [r.split("|")[6] for r in again] == [r.split("|")[6] for r in first]  # states
    scenes = [line for line in err.splitlines() if line.startswith("N=2;")]
    assert len(scenes) == 14 and all(f"(from {only})" in line for line in scenes)


def test_stored_only_rows_are_of_the_scenes_the_results_hold(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["--only", "hcp", "--mode", "timed", "--size", "2,1,2", "--size", "2,2,2"]
    with pytest.raises(SystemExit):
        verify_table.main([*args, "--stored-only"])
    assert "give one" in capsys.readouterr().err
    # the scenes of N = 2, M = 1 in the file; none of M = 2; none of N = 1 (no file)
    assert verify_table.main([*args[:-2], "--results", str(tmp_path)]) == 0
    made = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| `")]
    rows = _rows(capsys, *args, "--size", "1,1,1", "--results", str(tmp_path), "--stored-only")
    assert [r[2:5] for r in rows] == [["1", "1", "1"], ["2", "1", "2"], ["2", "2", "2"]]
    assert rows[0][5:] == ["", "", "", "not run"]
    assert rows[1][5] == made[0].split("|")[6].strip() == "1,352"
    assert rows[1][7:] == ["runs with `--results`", "ok"]
    assert rows[2][5] == "0" and rows[2][8] == "0 of 10 scenes (the other 10 not run): ok"


RESULTS = Path(__file__).resolve().parents[2] / "docs" / "verify" / "results"
README = RESULTS.parents[2] / "README.md"
MODE_OF = {"": "untimed", "timed": "timed", "any timing": "any-timing"}


def test_the_readme_rows_of_scenes_run_apart_are_the_results_kept_in_docs(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # each README row whose wall says "runs with `--results`" is verify_table --stored-only of
    # the results files kept in docs/verify/results: its states, cpu and verdict are theirs
    rows = [
        line
        for line in README.read_text(encoding="utf-8").splitlines()
        if line.startswith("| `hcp` |") and "| runs with `--results` |" in line
    ]
    assert len(rows) >= 5
    sizes: dict[str, list[str]] = {}
    for line in rows:
        cells = [c.strip() for c in line.strip("|").split("|")]
        sizes.setdefault(MODE_OF[cells[1]], []).append(",".join(cells[2:5]))
    made: list[str] = []
    for mode, wanted in sizes.items():
        given = [arg for size in wanted for arg in ("--size", size)]
        stored = ["--results", str(RESULTS), "--stored-only"]
        assert verify_table.main(["--only", "hcp", "--mode", mode, *given, *stored]) == 0
        made += [line for line in capsys.readouterr().out.splitlines() if line.startswith("| `")]
    assert sorted(made) == sorted(rows)


def test_stored_only_reads_the_results_without_writing_beside_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    kept = tmp_path / "kept"
    assert verify_table.main(["--only", "hcp", "--mode", "timed", "--size", "2,1,2",
                              "--results", str(kept)]) == 0  # fmt: skip
    (kept / "hcp-timed-N2.jsonl.lock").unlink()
    before = {p.name: p.read_bytes() for p in kept.iterdir()}
    kept.chmod(0o555)  # a checkout one may not write in (root may: the listing below tells)
    try:
        rows = _rows(capsys, "--only", "hcp", "--mode", "timed", "--size", "2,1,2",
                     "--results", str(kept), "--stored-only")  # fmt: skip
    finally:
        kept.chmod(0o755)
    assert rows[0][5] == "1,352" and rows[0][8] == "ok"
    assert {p.name: p.read_bytes() for p in kept.iterdir()} == before


def test_a_row_run_with_jobs_says_so_in_its_wall(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _rows(capsys, "--only", "hcp", "--mode", "timed", "--size", "2,1,2", "--jobs", "2")
    assert rows[0][5] == "1,352" and rows[0][7].endswith(" s (`--jobs 2`)")
