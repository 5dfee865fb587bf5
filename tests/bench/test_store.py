"""Nothing lost: corrupt records are recomputed, a failing episode is recorded as an error and
the sweep goes on, a worker that dies takes only its own episode with it."""

from __future__ import annotations

import json

from bench_helpers import CROWDED, DiesOn, tiny

from baselines.bench.cli import main
from baselines.bench.store import Store
from baselines.controllers import RandomController, ScriptController
from baselines.runner import evaluate

GRID = [
    "--controllers",
    "hcp",
    "--robots",
    "2",
    "--objects",
    "2",
    "--n-max",
    "2",
    "--area",
    "8",
    "--max-cycles",
    "300",
    "--backend",
    "serial",
    "--workers",
    "1",
]


def files(root):
    return {p.relative_to(root): p.read_bytes() for p in sorted((root / "records").rglob("*.json"))}


def test_corrupt_records_are_detected_and_recomputed(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path), "--seeds", "0-2", *GRID]) == 0
    before = files(tmp_path)
    assert len(before) == 3
    paths = sorted((tmp_path / "records").rglob("*.json"))
    paths[0].write_bytes(paths[0].read_bytes()[:40])  # torn
    edited = json.loads(paths[1].read_text())
    edited["metrics"]["ticks"] += 1  # altered: the checksum no longer matches
    paths[1].write_text(json.dumps(edited))
    stale = paths[2].parent / ".2.json.abc.tmp"  # a write a kill interrupted
    stale.write_text("{")
    capsys.readouterr()
    assert main(["run", "--out", str(tmp_path), "--seeds", "0-2", *GRID]) == 0
    err = capsys.readouterr().err
    assert "unreadable" in err and "checksum does not match" in err
    assert "1 already stored, 2 to run" in err and "removed 1 partial writes" in err
    assert files(tmp_path) == before
    assert not stale.exists()


def test_a_record_made_for_another_config_is_recomputed(tmp_path):
    store = Store(tmp_path)
    record = evaluate([ScriptController("hcp")], [tiny()], [0])[0]
    store.write(record)
    from baselines.runner import Task

    same = Task(tiny(), ScriptController("hcp"), 0)
    changed = Task(tiny(max_cycles=301), ScriptController("hcp"), 0)  # same name, other config
    assert store.plan([same]).kept == 1
    plan = store.plan([changed])
    assert plan.todo == [changed] and "digest differs" in plan.corrupt[0]


def test_an_episode_that_raises_is_an_error_record_and_the_sweep_goes_on():
    records = evaluate(
        [ScriptController("hcp")], [CROWDED], seeds=[3, 4, 5], workers=2, backend="processes"
    )
    status = {r["seed"]: r["status"] for r in records}
    assert status == {3: "truncated", 4: "error", 5: "truncated"}
    bad = records[1]
    assert "ValueError: could not draw a destination" in bad["error"]
    assert bad["metrics"] is None and "Traceback" in bad["traceback"]


def test_a_worker_that_dies_costs_only_its_own_episode():
    scene = tiny(max_cycles=150)
    records = evaluate([DiesOn(seed=1)], [scene], seeds=[0, 1, 2], workers=2, backend="processes")
    assert [r["status"] == "error" for r in records] == [False, True, False]
    assert records[1]["error"].startswith("worker died")
    plain = evaluate([RandomController()], [scene], seeds=[0, 2])
    for died, ok in zip([records[0], records[2]], plain, strict=True):
        assert died["metrics"] == ok["metrics"]
