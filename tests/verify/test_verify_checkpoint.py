"""A scene saved part way (``verify --checkpoints``) and explored on gives what an uninterrupted
run gives: the same graph state for state and edge for edge, the same findings and traces."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from protocols import load
from protocols.verify import checkpoint
from protocols.verify.explore import Graph, explore
from protocols.verify.model import System
from protocols.verify.run import verify
from protocols.verify.world import Scene

SCENE = Scene(2, (0, 1, 1), (2, 2, 1))  # hcp, N = 2: 31,990 states


class Stop(Exception):
    """Stands for the run being killed just after a save."""


def _same(a: Graph, b: Graph) -> None:
    assert (a.size, a.expanded, a.truncated) == (b.size, b.expanded, b.truncated)
    for name in checkpoint.ARRAYS:
        assert getattr(a, name).tolist() == getattr(b, name).tolist(), name
    assert [p.values for p in a._parts] == [p.values for p in b._parts]
    assert a._classes.values == b._classes.values
    assert (a.initial, a.undeclared, a.flagged, a.fired) == (
        b.initial,
        b.undeclared,
        b.flagged,
        b.fired,
    )


def test_a_graph_saved_part_way_and_explored_on_is_the_uninterrupted_one(tmp_path: Path) -> None:
    system = System(load("hcp"), 2)
    whole = explore(system, [SCENE], 10**7)
    path = tmp_path / "scene.ckpt"
    of = {"scene": str(SCENE)}

    def save_and_stop(g: Graph, seconds: float) -> None:
        checkpoint.save(path, g, of, seconds, 1.5)
        raise Stop

    with pytest.raises(Stop):
        explore(System(load("hcp"), 2), [SCENE], 10**7, save_and_stop, 0.0)
    loaded = checkpoint.load(path, of)
    assert loaded is not None
    part, cpu = loaded
    seconds = checkpoint.peek(path)["seconds"]  # type: ignore[index]
    assert part.expanded == 16_384 < part.size < whole.size and cpu == 1.5
    assert part.seconds == seconds > 0
    # every key found again through the index made afresh, and nothing else
    assert all(part.find(part.key(i)) == i for i in range(part.size))
    assert part.find(whole.key(whole.size - 1)) is None
    on = explore(System(load("hcp"), 2), [SCENE], 10**7, resume=part)  # a fresh system
    _same(on, whole)
    assert on.seconds >= seconds


def test_a_run_killed_after_a_save_explores_on_from_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    script = load("hcp-literal")  # its findings' traces must come out the same too
    scenes = [[(0, 2), (0, 2)]]
    plain = verify(script, 2, 2, 2, scene_list=scenes)
    assert {f.prop for f in plain.findings} == {"completion", "progress"}
    folder = tmp_path / "checkpoints"
    real_save = checkpoint.save
    saves: list[int] = []

    def save_then_die(path, g, of, seconds, cpu):  # type: ignore[no-untyped-def]
        real_save(path, g, of, seconds, cpu)
        saves.append(g.expanded)
        raise Stop

    monkeypatch.setattr(checkpoint, "save", save_then_die)
    with pytest.raises(Stop):
        verify(script, 2, 2, 2, scene_list=scenes, checkpoints=folder, checkpoint_every=1e-9)
    assert saves == [16_384] and len(list(folder.iterdir())) == 1
    monkeypatch.setattr(checkpoint, "save", real_save)
    (saved,) = folder.iterdir()
    held = checkpoint.peek(saved)
    assert held is not None and held["expanded"] == 16_384 < held["size"]
    with pytest.raises(ValueError, match=f"holds {held['size']:,} states, past the state limit"):
        verify(script, 2, 2, 2, scene_list=scenes, checkpoints=folder, limit=held["size"] - 1)
    assert saved.exists()  # refused before anything was explored or removed
    said: list[str] = []
    again = verify(  # another limit than the killed run's (5,000,000), within it: taken up
        script, 2, 2, 2, scene_list=scenes, checkpoints=folder, progress=said.append,
        limit=held["size"] + 1_000_000,
    )  # fmt: skip
    assert any("taken up from" in line and "16384 expanded" in line for line in said)
    assert again.states == plain.states == 26_625
    assert again.findings == plain.findings and again.reports == plain.reports
    assert again.traces == plain.traces
    _same(again.graph, plain.graph)
    assert list(folder.iterdir()) == []  # the scene is done: its checkpoint is gone


def test_a_checkpoint_not_whole_or_of_another_scene_is_refused(tmp_path: Path) -> None:
    g = explore(System(load("hcp"), 2), [SCENE], 20_000)
    path = tmp_path / "scene.ckpt"
    checkpoint.save(path, g, {"scene": "a"}, 1.0, 1.0)
    with pytest.raises(ValueError, match="of another scene or setting"):
        checkpoint.load(path, {"scene": "b"})
    whole = path.read_bytes()
    path.write_bytes(whole[:-10])
    with pytest.raises(ValueError, match="ends inside _cls: remove it"):
        checkpoint.load(path, {"scene": "a"})
    path.write_bytes(whole + b"x")
    with pytest.raises(ValueError, match="bytes past its arrays"):
        checkpoint.load(path, {"scene": "a"})
    path.write_bytes(b'{"format": "something else"}\n')
    with pytest.raises(ValueError, match="not a checkpoint of ost-verify-checkpoint/1"):
        checkpoint.load(path, {"scene": "a"})
    assert checkpoint.load(tmp_path / "none.ckpt", {"scene": "a"}) is None


def test_checkpoint_names_differ_by_setting_and_scene(tmp_path: Path) -> None:
    a = checkpoint.path_for(tmp_path, {"robots": 2}, "s")
    assert a.parent == tmp_path and a.suffix == ".ckpt"
    assert a == checkpoint.path_for(tmp_path, {"robots": 2}, "s")
    others = [
        checkpoint.path_for(tmp_path, {"robots": 3}, "s"),
        checkpoint.path_for(tmp_path, {"robots": 2}, "t"),
    ]
    assert a not in others and len(set(others)) == 2


def test_bad_checkpoint_arguments_are_refused_before_anything_runs(tmp_path: Path) -> None:
    for bad in (0, -1.0, True, "15"):
        with pytest.raises(ValueError, match="checkpoint_every must be a number of seconds > 0"):
            verify(load("hcp"), 1, 1, 1, checkpoints=tmp_path, checkpoint_every=bad)
    file = tmp_path / "a-file"
    file.write_text("x")
    with pytest.raises(ValueError, match="checkpoints must be a folder"):
        verify(load("hcp"), 1, 1, 1, checkpoints=file)


def test_the_cli_saves_a_scene_as_it_goes_and_removes_it_once_done(tmp_path: Path) -> None:
    folder = tmp_path / "checkpoints"
    args = ["--robots", "2", "--scene", "0:2,1:2,1:1", "--progress"]
    args += ["--checkpoints", str(folder), "--checkpoint-minutes", "1e-9"]
    out = subprocess.run(
        [sys.executable, "-m", "protocols", "verify", "hcp", *args],
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert ": saved at " in out.stderr and str(folder) in out.stderr
    assert "31990 states" in out.stderr and list(folder.iterdir()) == []


def test_a_save_that_fails_leaves_the_exploring_and_the_last_save_alone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = tmp_path / "checkpoints"

    def disk_full(path, g, of, seconds, cpu):  # type: ignore[no-untyped-def]
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(checkpoint, "save", disk_full)
    said: list[str] = []
    scenes = [[(0, 2), (1, 2), (1, 1)]]
    v = verify(load("hcp"), 2, 3, 2, scene_list=scenes, checkpoints=folder,
               checkpoint_every=1e-9, progress=said.append)  # fmt: skip
    assert v.ok and v.states == 31_990
    assert any("not saved to" in line and "No space left on device" in line for line in said)


def test_a_save_of_a_scene_the_results_file_holds_is_removed(tmp_path: Path) -> None:
    folder, results = tmp_path / "checkpoints", tmp_path / "results.jsonl"
    scenes = [[(0, 1)], [(1, 1)]]
    verify(load("hcp"), 2, 1, 1, scene_list=scenes, results=results)
    g = explore(System(load("hcp"), 2), [Scene(2, (0,), (1,))], 10**6)
    setting = json.loads(results.read_text().splitlines()[0])
    stale = checkpoint.path_for(folder, setting, str(Scene(2, (0,), (1,))))
    checkpoint.save(stale, g, {}, 1.0, 1.0)
    other = checkpoint.path_for(folder, {**setting, "robots": 3}, str(Scene(2, (0,), (1,))))
    checkpoint.save(other, g, {}, 1.0, 1.0)  # another setting's: not this run's
    v = verify(load("hcp"), 2, 1, 1, scene_list=scenes, results=results, checkpoints=folder)
    assert v.reused == 2 and not stale.exists() and other.exists()
