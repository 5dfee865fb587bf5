"""``verify --results FILE``: a run that stops keeps every scene it finished, and a rerun with
the file takes those scenes from it and explores only the rest, to the verdict a run without
the file gives."""

from __future__ import annotations

import json
import threading

import pytest

import protocols.verify.run as run
from protocols import load
from protocols.cli import main
from protocols.loader import shipped_dir
from protocols.verify.results import ResultsFile, Stored, script_digest, settings
from protocols.verify.run import verify

SCRIPT = "hcp-no-deadlock-handling"  # 10 scenes at N = 2, M = 2; deadlock and completion fail


def _same(a, b):
    """The verdicts agree on everything a run reports."""
    assert [f.prop for f in a.findings] == [f.prop for f in b.findings]
    assert [f.message for f in a.findings] == [f.message for f in b.findings]
    assert a.reports == b.reports
    assert json.dumps(a.traces, sort_keys=True) == json.dumps(b.traces, sort_keys=True)
    assert (a.states, a.scenes, a.incomplete, a.complete_depth) == (
        b.states,
        b.scenes,
        b.incomplete,
        b.complete_depth,
    )


class _Stop(Exception):
    pass


def _explored(monkeypatch, stop_after=None):
    """Count the scenes explored; raise _Stop on the one after ``stop_after``."""
    seen: list[str] = []
    real = run._scene_result

    def counting(system, name, one, limit, keep, progress=None, **more):
        if stop_after is not None and len(seen) == stop_after:
            raise _Stop
        seen.append(str(one))
        return real(system, name, one, limit, keep, progress, **more)

    monkeypatch.setattr(run, "_scene_result", counting)
    return seen


def test_a_stopped_run_goes_on_where_it_stopped(tmp_path, monkeypatch):
    fresh = verify(load(SCRIPT), 2, 2, 2)
    path = tmp_path / "results.jsonl"
    seen = _explored(monkeypatch, stop_after=4)
    with pytest.raises(_Stop):
        verify(load(SCRIPT), 2, 2, 2, results=path)
    lines = path.read_text().splitlines()
    assert len(lines) == 1 + 4  # the header and the four scenes finished before the stop
    assert [json.loads(x)["scene"] for x in lines[1:]] == seen
    monkeypatch.undo()
    rest = _explored(monkeypatch)
    again = verify(load(SCRIPT), 2, 2, 2, results=path)
    assert len(rest) == fresh.scenes - 4 and not set(rest) & set(seen)
    assert again.reused == 4
    _same(again, fresh)
    # a third run explores nothing and still reports the findings, traces included
    rest.clear()
    third = verify(load(SCRIPT), 2, 2, 2, results=path)
    assert rest == [] and third.reused == fresh.scenes
    _same(third, fresh)
    assert "10 of them from" in third.summary()


def test_the_scenes_of_a_smaller_size_serve_a_larger_one(tmp_path, monkeypatch):
    path = tmp_path / "results.jsonl"
    small = verify(load("hcp"), 2, 1, 2, results=path)
    seen = _explored(monkeypatch)
    one = verify(load("hcp"), 2, 1, 2, results=path, scene=[(1, 2)])
    assert seen == [] and one.reused == 1 and one.ok and small.ok
    assert one.states == next(
        json.loads(x)["states"]
        for x in path.read_text().splitlines()[1:]
        if json.loads(x)["scene"] == "N=2; o0: n=2 in subarea 1"
    )


def test_workers_keep_the_file_too(tmp_path):
    path = tmp_path / "results.jsonl"
    fresh = verify(load(SCRIPT), 2, 2, 2)
    parallel = verify(load(SCRIPT), 2, 2, 2, jobs=2, results=path)
    assert len(path.read_text().splitlines()) == 1 + fresh.scenes
    _same(parallel, fresh)
    _same(verify(load(SCRIPT), 2, 2, 2, results=path), fresh)


def test_two_runs_on_one_file_keep_both_runs_scenes(tmp_path):
    # two runs each given half of the scenes and the same FILE, started before either wrote
    path = tmp_path / "results.jsonl"
    scenes = [[(a, 1), (b, 2)] for a in (0, 1) for b in (0, 1)]
    script = load(SCRIPT)
    header = settings(script, 2, False, None, run._system(script, 2, False, None).reductions)
    first, second = ResultsFile(path, header), ResultsFile(path, header)
    alone = verify(script, 2, 2, 2, scene_list=scenes)
    for book, half in ((first, scenes[:2]), (second, scenes[2:])):
        for one in half:
            r = run._scene_result(run._system(script, 2, False, None), SCRIPT,
                                  run._scene(one, 2, 2, 2), 5_000_000, False)  # fmt: skip
            book.add(r.stored(5_000_000))
    kept = ResultsFile(path, header).done
    assert sorted(kept) == sorted(str(run._scene(one, 2, 2, 2)) for one in scenes)
    taken = verify(script, 2, 2, 2, scene_list=scenes, results=path)
    _same(taken, alone)  # every scene from the file, none explored again


def test_runs_adding_at_once_lose_no_scene(tmp_path):
    path = tmp_path / "results.jsonl"
    script = load(SCRIPT)
    header = settings(script, 2, False, None, run._system(script, 2, False, None).reductions)
    made = [
        Stored(f"scene {k}", k + 1, 0.0, 0.0, 10, False, 0, []) for k in range(4 * 25)
    ]  # fmt: skip

    def one_run(part: int) -> None:
        book = ResultsFile(path, header)
        for r in made[part::4]:
            book.add(r)

    threads = [threading.Thread(target=one_run, args=(part,)) for part in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    kept = ResultsFile(path, header).done
    assert sorted(kept) == sorted(r.scene for r in made)
    assert all(kept[r.scene].states == r.states for r in made)


def test_an_unfinished_scene_is_taken_only_at_its_own_limit(tmp_path, monkeypatch):
    path = tmp_path / "results.jsonl"
    scene = [(0, 2), (1, 2)]
    first = verify(load("hcp"), 2, 2, 2, limit=500, scene=scene, results=path)
    assert first.truncated
    seen = _explored(monkeypatch)
    same = verify(load("hcp"), 2, 2, 2, limit=500, scene=scene, results=path)
    assert seen == [] and same.reused == 1 and same.truncated
    assert same.complete_depth == first.complete_depth
    whole = verify(load("hcp"), 2, 2, 2, limit=5_000_000, scene=scene, results=path)
    assert len(seen) == 1 and whole.reused == 0 and whole.ok  # explored again, to the end
    finished = verify(load("hcp"), 2, 2, 2, limit=500, scene=scene, results=path)
    assert finished.reused == 1 and finished.ok  # a finished scene stands for any limit


def test_a_new_file_is_claimed_before_any_scene_is_run(tmp_path, monkeypatch):
    # two runs of different settings given one path where there is no file: the one that
    # comes second is refused before it explores, not after its first scene
    path = tmp_path / "results.jsonl"
    script = load(SCRIPT)
    header = settings(script, 2, False, None, run._system(script, 2, False, None).reductions)
    ResultsFile(path, header)
    assert path.read_text().splitlines() == [json.dumps(header, sort_keys=True)]
    seen = _explored(monkeypatch)
    with pytest.raises(ValueError, match="written by another setting"):
        verify(load("hcp"), 2, 1, 2, results=path)
    assert seen == [] and path.read_text().splitlines() == [json.dumps(header, sort_keys=True)]
    assert verify(script, 2, 1, 2, results=path).reused == 0  # its own setting takes it


def test_a_file_replaced_mid_run_by_another_setting_loses_none_of_this_runs_scenes(tmp_path):
    path = tmp_path / "results.jsonl"
    script = load(SCRIPT)
    header = settings(script, 2, False, None, run._system(script, 2, False, None).reductions)
    other = settings(script, 3, False, None, run._system(script, 3, False, None).reductions)
    book = ResultsFile(path, header)
    book.add(Stored("scene 1", 11, 0.0, 0.0, 10, False, 0, []))
    path.unlink()
    ResultsFile(path, other).add(Stored("theirs", 5, 0.0, 0.0, 10, False, 0, []))
    theirs = path.read_bytes()
    with pytest.raises(ValueError, match="written by another setting") as err:
        book.add(Stored("scene 2", 22, 0.0, 0.0, 10, False, 0, []))
    assert path.read_bytes() == theirs  # not overwritten
    aside = book.aside()
    assert f"the 2 scenes this run knows of its setting kept in {aside}" in str(err.value)
    kept = ResultsFile(aside, header).done  # a results file of this run's setting
    assert {k: r.states for k, r in kept.items()} == {"scene 1": 11, "scene 2": 22}


def test_a_file_removed_mid_run_comes_back_with_every_scene_it_held(tmp_path):
    path = tmp_path / "results.jsonl"
    script = load(SCRIPT)
    header = settings(script, 2, False, None, run._system(script, 2, False, None).reductions)
    ResultsFile(path, header).add(Stored("earlier", 7, 0.0, 0.0, 10, False, 0, []))
    book = ResultsFile(path, header)  # a later run, which reads the earlier run's scene
    book.add(Stored("scene 1", 11, 0.0, 0.0, 10, False, 0, []))
    path.unlink()
    book.add(Stored("scene 2", 22, 0.0, 0.0, 10, False, 0, []))
    kept = ResultsFile(path, header).done
    assert {k: r.states for k, r in kept.items()} == {"earlier": 7, "scene 1": 11, "scene 2": 22}


@pytest.mark.parametrize(
    ("change", "named"),
    [
        ({"script": load("hcp")}, "script_sha256"),
        ({"robots": 3, "objects": 1}, "robots"),
        ({"approach_failures": True}, "approach_failures"),
        ({"timed": {"calm": ("WAITING",)}}, "timed"),
    ],
)
def test_a_file_of_another_setting_is_refused_untouched(tmp_path, change, named):
    path = tmp_path / "results.jsonl"
    verify(load(SCRIPT), 2, 1, 2, results=path)
    before = path.read_bytes()
    args = {"script": load(SCRIPT), "robots": 2, "objects": 1, "n_max": 2} | change
    with pytest.raises(ValueError, match=named) as err:
        verify(**args, results=path)
    assert "give another path, or remove it" in str(err.value)
    assert path.read_bytes() == before


def test_the_timed_defaults_written_or_not_are_one_setting(tmp_path):
    path = tmp_path / "results.jsonl"
    verify(load("hcp"), 2, 1, 2, timed={}, results=path)
    again = verify(load("hcp"), 2, 1, 2, timed={"latency": 1, "wait_timeout": 6}, results=path)
    assert again.reused == again.scenes
    with pytest.raises(ValueError, match="timed"):
        verify(load("hcp"), 2, 1, 2, timed={"wait_timeout": 7}, results=path)


@pytest.mark.parametrize(
    ("text", "said"),
    [
        ("", "line 1: not a results file"),
        ("{not json\n", "line 1: not a results header"),
        ('{"format": "other/1"}\n', "line 1: not a results file"),
    ],
)
def test_a_file_that_is_not_results_is_refused(tmp_path, text, said):
    path = tmp_path / "results.jsonl"
    path.write_text(text)
    with pytest.raises(ValueError, match=said):
        verify(load(SCRIPT), 2, 1, 2, results=path)
    assert path.read_text() == text


def test_a_torn_scene_line_is_named(tmp_path):
    path = tmp_path / "results.jsonl"
    verify(load(SCRIPT), 2, 1, 2, results=path)
    lines = path.read_text().splitlines()
    path.write_text("\n".join([*lines[:2], lines[2][:40]]) + "\n")
    with pytest.raises(ValueError, match="line 3: not a scene's result"):
        verify(load(SCRIPT), 2, 1, 2, results=path)


def test_the_digest_follows_the_rules_not_the_layout(tmp_path):
    text = (shipped_dir() / "hcp.ost").read_text()
    moved = tmp_path / "moved.ost"
    moved.write_text("# a comment moves every line down\n\n" + text)
    edited = tmp_path / "edited.ost"
    x19 = "  X19: (WAITING, R-isblocked, S-notblocked, -) if not-waiting-at-job\n"
    assert text.count(x19) == 1
    edited.write_text(text.replace(x19, ""))
    assert script_digest(load(moved)) == script_digest(load("hcp"))
    assert script_digest(load(edited)) != script_digest(load("hcp"))


def test_the_command_line_takes_results(tmp_path, capsys):
    path = tmp_path / "results.jsonl"
    args = ["verify", SCRIPT, "--robots", "2", "--objects", "1", "--results", str(path)]
    assert main(args) == 0
    assert main([*args, "--progress"]) == 0
    out = capsys.readouterr()
    assert f"(from {path}): ok" in out.err
    assert f"4 of them from {path}" in out.out
    assert main(["verify", "hcp", "--robots", "2", "--objects", "1", "--results", str(path)]) == 2
    assert "written by another setting" in capsys.readouterr().out


# --stored-only: the verdict of the scenes a results file holds, exploring none, the scenes of
# the size it lacks named as not run; once it holds every scene, the verdict of a run without it
TWO_N2 = [[(0, 2), (0, 2)], [(0, 2), (1, 2)]]  # hcp-no-deadlock-handling deadlocks in both


def test_a_part_of_the_size_is_reported_as_such_and_nothing_is_explored(tmp_path, monkeypatch):
    path = tmp_path / "results.jsonl"
    part = verify(load(SCRIPT), 2, 2, 2, scene_list=[[(0, 1), (1, 1)], *TWO_N2], results=path)
    seen = _explored(monkeypatch)
    stored = verify(load(SCRIPT), 2, 2, 2, results=path, stored_only=True)
    assert seen == []
    assert (stored.scenes, stored.states, stored.reused) == (3, part.states, 3)
    assert len(stored.not_run) == 7 and not set(stored.not_run) & {
        str(run._scene(one, 2, 2, 2)) for one in [[(0, 1), (1, 1)], *TWO_N2]
    }
    assert (
        [f.prop for f in stored.findings]
        == [f.prop for f in part.findings]
        == [
            "deadlock",
            "completion",
        ]
    )
    assert stored.reports == part.reports and not stored.ok
    assert "PARTIAL (7 of the 10 scenes not run; the 3 run: FAIL: deadlock, completion)" in (
        stored.summary()
    )
    monkeypatch.undo()
    fresh = verify(load(SCRIPT), 2, 2, 2, results=path)  # the other 7 explored into the file
    seen = _explored(monkeypatch)
    whole = verify(load(SCRIPT), 2, 2, 2, results=path, stored_only=True)
    assert seen == [] and whole.not_run == []
    _same(whole, fresh)
    assert "PARTIAL" not in whole.summary()


def test_a_clean_part_is_not_ok_until_the_file_holds_every_scene(tmp_path):
    path = tmp_path / "results.jsonl"
    verify(load("hcp"), 2, 1, 2, scene=[(1, 2)], results=path)
    part = verify(load("hcp"), 2, 1, 2, results=path, stored_only=True)
    assert not part.findings and not part.truncated and not part.ok
    assert part.summary().endswith("PARTIAL (3 of the 4 scenes not run; the 1 run: ok)")
    verify(load("hcp"), 2, 1, 2, results=path)
    assert verify(load("hcp"), 2, 1, 2, results=path, stored_only=True).ok


def test_an_unfinished_scene_is_taken_whatever_its_limit(tmp_path, monkeypatch):
    path = tmp_path / "results.jsonl"
    scene = [(0, 2), (1, 2)]
    first = verify(load("hcp"), 2, 2, 2, limit=500, scene=scene, results=path)
    seen = _explored(monkeypatch)
    stored = verify(load("hcp"), 2, 2, 2, scene=scene, results=path, stored_only=True)
    assert seen == [] and stored.reused == 1 and stored.truncated
    assert (stored.states, stored.complete_depth) == (first.states, first.complete_depth)
    assert "INCOMPLETE" in stored.summary()


def test_it_needs_a_file_that_is_there(tmp_path):
    missing = tmp_path / "results.jsonl"
    with pytest.raises(ValueError, match="give results"):
        verify(load("hcp"), 2, 1, 2, stored_only=True)
    with pytest.raises(ValueError, match=f"no file {missing}"):
        verify(load("hcp"), 2, 1, 2, results=missing, stored_only=True)
    assert not missing.exists()
    with pytest.raises(ValueError, match="stored_only must be True or False"):
        verify(load("hcp"), 2, 1, 2, results=missing, stored_only=1)  # type: ignore[arg-type]


def test_the_command_line_takes_stored_only(tmp_path, capsys):
    path = tmp_path / "results.jsonl"
    args = ["verify", "hcp", "--robots", "2", "--objects", "1", "--results", str(path)]
    assert main([*args, "--stored-only"]) == 2
    assert "no file" in capsys.readouterr().out
    assert main([*args, "--scene", "0:1"]) == 0
    capsys.readouterr()
    assert main([*args, "--n-max", "2", "--stored-only", "--progress"]) == 1  # 3 of 4 lacking
    out = capsys.readouterr()
    assert "PARTIAL (3 of the 4 scenes not run; the 1 run: ok)" in out.out
    assert "0 of 4 scenes to explore, 1 taken from" in out.err and "3 not run" in out.err
