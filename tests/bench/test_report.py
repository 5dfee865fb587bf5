"""ost-bench report: the files from a tiny real sweep, and the claims' verdicts on records whose
answer is known by construction."""

from __future__ import annotations

import copy

import pytest
from bench_helpers import tiny

from baselines.bench.claims import check_all
from baselines.bench.cli import main
from baselines.bench.report import write_report
from baselines.bench.store import Store
from baselines.controllers import ScriptController
from baselines.records import checksum
from baselines.runner import evaluate

FIGURES = (
    "time_vs_robots",
    "time_vs_objects",
    "waiting_vs_robots",
    "deadlock_rates",
    "message_cost",
)


def test_report_of_a_tiny_sweep_writes_markdown_figures_and_claims(tmp_path):
    out = str(tmp_path)
    assert (
        main(
            [
                "run",
                "--out",
                out,
                "--robots",
                "2,3",
                "--objects",
                "1",
                "--n-max",
                "2",
                "--area",
                "8",
                "--max-cycles",
                "500",
                "--seeds",
                "0",
                "--controllers",
                "hcp,hcp-no-deadlock-handling",
                "--backend",
                "serial",
            ]
        )
        == 0
    )
    assert main(["report", out]) == 0
    text = (tmp_path / "report.md").read_text()
    assert text.startswith("# ost-bench report\n\n4 episodes")
    for claim in check_all(list(Store(tmp_path).all())):
        assert f"| {claim.claim} | **{claim.verdict}** |" in text
    for name in ("time_vs_robots", "waiting_vs_robots", "deadlock_rates", "message_cost"):
        png = tmp_path / "figures" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"(figures/{name}.png)" in text
    assert "| n2-m1-k2-a8x8-l1-tauto-pindex | hcp | 1 |" in text


@pytest.fixture(scope="module")
def template():
    return evaluate([ScriptController("hcp")], [tiny()], [0])[0]


def fake(template, scene, config, seed, seconds, waiting, unresolved=0):
    """A record of ``scene`` with the given outcome, from a real one (checksum renewed)."""
    r = copy.deepcopy(template)
    r["scene"], r["scene_config"], r["seed"] = scene, config, seed
    r["config"].update(config)
    m = r["metrics"]
    m.update(
        seconds=seconds,
        completion_seconds=seconds,
        completed=not unresolved,
        waiting_seconds_per_robot=waiting,
        deadlocks_unresolved=unresolved,
        deadlocks_entered=unresolved,
    )
    r["status"] = "deadlock" if unresolved else "completed"
    r["checksum"] = checksum(r)
    return r


def test_claims_on_constructed_records(template, tmp_path):
    base = dict(template["scene_config"])
    records = []
    for seed in range(8):
        jitter = 0.1 * (seed % 3)
        for m in (2, 4, 8, 12):  # T = 30 + 10 M exactly linear (plus a little noise)
            cfg = {**base, "n_robots": 3, "n_objects": m}
            records.append(fake(template, f"m{m}", cfg, seed, 30 + 10 * m + jitter, 5.0))
        for n in (2, 4, 8):  # T = 400 (2 / N)^1.5: a super-linear speed-up; waiting falls
            cfg = {**base, "n_robots": n, "n_objects": 20}
            t = 400 * (2 / n) ** 1.5 + jitter
            records.append(fake(template, f"n{n}", cfg, seed, t, 40.0 / n + jitter))
    verdicts = {c.claim: c for c in check_all(records)}
    linear = verdicts["Completion time grows linearly with the number of objects M"]
    assert linear.verdict == "reproduced" and "10.0 s per object" in linear.numbers
    assert verdicts["The speed-up with N is super-linear"].verdict == "reproduced"
    assert verdicts["More robots markedly reduce waiting time"].verdict == "reproduced"
    assert verdicts["HCP is deadlock-free"].verdict == "reproduced"
    assert "0/56 (< 5.36%, rule of three)" in verdicts["HCP is deadlock-free"].numbers

    # one episode left in a deadlock breaks deadlock-freedom; quadratic times break linearity
    for r in records:
        if r["scene"].startswith("m"):
            m = r["scene_config"]["n_objects"]
            r.update(fake(template, r["scene"], r["scene_config"], r["seed"], 30 + m**3, 5.0))
    records[0] = fake(template, "m2", records[0]["scene_config"], 0, 50.0, 5.0, unresolved=1)
    verdicts = {c.claim: c for c in check_all(records)}
    assert verdicts["HCP is deadlock-free"].verdict == "not reproduced"
    linear = verdicts["Completion time grows linearly with the number of objects M"]
    assert linear.verdict == "not reproduced" and "(convex)" in linear.numbers

    store = Store(tmp_path)
    for r in records:
        store.write(r)
    written = write_report(tmp_path)
    assert {p.name for p in written} == {f"{n}.png" for n in FIGURES} - {"message_cost.png"} | {
        "report.md"
    }
