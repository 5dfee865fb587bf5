"""A long exploration says how far it has got: the report is called while the graph grows,
with what is explored so far, and changes nothing of what is explored."""

from __future__ import annotations

import itertools

from protocols import load
from protocols.verify import run
from protocols.verify.explore import Graph, explore, scenes
from protocols.verify.model import System
from protocols.verify.run import _scene_result


def _system() -> System:
    return System(load("hcp"), 2)


def test_the_report_sees_the_graph_grow_and_changes_nothing() -> None:
    seen: list[tuple[int, int, float]] = []

    def report(g: Graph, seconds: float) -> None:
        seen.append((g.size, g.expanded, seconds))

    chosen = scenes(2, 2, 2)
    quiet = explore(_system(), chosen, 5_000_000)
    told = explore(_system(), chosen, 5_000_000, report, every=0.0)
    assert quiet.size == told.size > 40_000
    assert [quiet.targets(i).tolist() for i in range(quiet.size)] == [
        told.targets(i).tolist() for i in range(told.size)
    ]
    # every 16,384 states expanded, with every=0: one report at each multiple of it
    assert [e for _, e, _ in seen] == [16_384 * k for k in range(1, told.size // 16_384 + 1)]
    sizes = [s for s, _, _ in seen]
    assert all(e < s for s, e, _ in seen) and sizes == sorted(sizes)
    assert all(a <= b for (_, _, a), (_, _, b) in itertools.pairwise(seen))


def test_a_report_comes_only_after_the_interval() -> None:
    seen: list[int] = []
    explore(_system(), scenes(2, 2, 2), 5_000_000, lambda g, s: seen.append(g.size), every=1e9)
    assert seen == []


def test_a_scene_result_prints_its_lines_through_progress(monkeypatch) -> None:
    lines: list[str] = []
    one = run._scene([(0, 2), (0, 2), (0, 2)], 2, 3, 2)  # 17,247 states
    r = _scene_result(_system(), "hcp", one, 5_000_000, False, lines.append)
    assert r.states > 0 and not r.found
    assert lines == []  # explored within a minute, too small for a notice: nothing printed
    monkeypatch.setattr(run, "PROGRESS_SECONDS", 0.0)
    monkeypatch.setattr(run, "CHECK_NOTICE", 1)
    r = _scene_result(_system(), "hcp", one, 5_000_000, False, lines.append)
    *so_far, checking = lines
    assert len(so_far) == r.states // 16_384 >= 1
    for line in so_far:
        assert line.startswith(f"{one}: ")
        rest = line[len(f"{one}: ") :]
        words = rest.replace(",", "").split()
        states, depth = int(words[0]), int(words[words.index("depth") + 1])
        assert words[1:4] == ["states", "so", "far"]
        assert 16_384 < states <= r.states and depth > 0
    assert checking.startswith(f"{one}: {r.states} states explored in ")
    assert checking.endswith("; checking them")


def test_a_run_first_says_how_many_scenes_it_has_to_explore(tmp_path) -> None:
    path = tmp_path / "results.jsonl"
    chosen = [[(0, 1), (1, 2)], [(0, 2), (1, 2)], [(1, 1), (1, 1)]]
    first: list[str] = []
    run.verify(load("hcp"), 2, 2, 2, progress=first.append, scene_list=chosen[:2], results=path)
    assert first[0] == "hcp: 2 of 2 scenes to explore" and len(first) == 3
    again: list[str] = []
    run.verify(load("hcp"), 2, 2, 2, progress=again.append, scene_list=chosen, results=path)
    assert again[0] == f"hcp: 1 of 3 scenes to explore, 2 taken from {path}"
    assert [line.endswith(f"(from {path}): ok") for line in again[1:]] == [True, True, False]


def test_workers_lines_come_to_the_callers_callback_each_scenes_in_order(
    monkeypatch, capfd
) -> None:
    monkeypatch.setattr(run, "PROGRESS_SECONDS", 0.0)  # the workers are told these settings
    monkeypatch.setattr(run, "CHECK_NOTICE", 1)
    chosen = [[(0, 2), (0, 2), (0, 2)], [(0, 2), (0, 2), (1, 2)], [(0, 1), (1, 1), (1, 1)]]
    lines: list[str] = []
    verdict = run.verify(load("hcp"), 2, 3, 2, progress=lines.append, scene_list=chosen, jobs=2)
    assert verdict.ok
    assert capfd.readouterr().err == ""  # nothing printed by the workers themselves
    assert lines[0] == "hcp: 3 of 3 scenes to explore"
    names = [str(run._scene(c, 2, 3, 2)) for c in chosen]
    for name in names:
        own = [line[len(name) + 2 :] for line in lines if line.startswith(f"{name}: ")]
        *so_far, checking, result = own
        assert all(" states so far, depth " in line for line in so_far)
        assert checking.endswith("; checking them") and result.endswith(": ok")
        states = int(result.split()[0])
        assert len(so_far) == states // 16_384  # every report the scene made, none lost
    assert all(any(line.startswith(f"{name}: ") for name in names) for line in lines[1:])
    assert any(line.startswith(f"{names[0]}: ") and "so far" in line for line in lines)
