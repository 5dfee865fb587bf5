"""What the docs show of the verification results kept in docs/verify/results is made from
those files (``docs/sync_results.py``): the README's rows of scenes run apart and its summary's
untimed N = 3, M = 3 count, and docs/verification.md's tables of untimed N = 3."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _sync():
    spec = importlib.util.spec_from_file_location("sync_results", ROOT / "docs" / "sync_results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_docs_show_the_kept_results_as_they_are() -> None:
    sync = _sync()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    verification = (ROOT / "docs" / "verification.md").read_text(encoding="utf-8")
    assert sync.synced_readme(readme) == readme, "run: python docs/sync_results.py"
    assert sync.synced_verification(verification) == verification, (
        "run: python docs/sync_results.py"
    )


def test_a_scene_taken_out_of_the_kept_file_changes_every_place_that_counts_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    sync = _sync()
    kept = sync.UNTIMED_N3.read_text(encoding="utf-8").splitlines()
    scene = "N=3; o0: n=1 in subarea 0, o1: n=3 in subarea 0, o2: n=3 in subarea 0"  # 0:1,0:3,0:3
    gone = next(i for i, x in enumerate(kept) if f'"scene": "{scene}"' in x)
    folder = tmp_path / "results"
    folder.mkdir()
    for f in sync.KEPT.iterdir():
        if f.suffix == ".jsonl":
            (folder / f.name).write_text(f.read_text(encoding="utf-8"), encoding="utf-8")
    fewer = folder / sync.UNTIMED_N3.name
    fewer.write_text("\n".join(kept[:gone] + kept[gone + 1 :]) + "\n", encoding="utf-8")
    monkeypatch.setattr(sync, "KEPT", folder)
    monkeypatch.setattr(sync, "UNTIMED_N3", fewer)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    verification = (ROOT / "docs" / "verification.md").read_text(encoding="utf-8")
    before = next(x for x in readme.splitlines() if x.startswith(sync.SUMMARY))
    clean = int(before.split("N = 3, M = 3, n <= 3: ")[1].split(" of ")[0])
    after = sync.synced_readme(readme)
    row = next(x for x in after.splitlines() if x.startswith(sync.SUMMARY))
    assert f"N = 3, M = 3, n <= 3: {clean - 1} of 165" in row
    assert f"the other {165 - clean + 1} " in row
    assert "17 of 18 of n 1, 3, 3" in row
    table = next(x for x in after.splitlines() if x.startswith("| `hcp` |  | 3 | 3 | 3 |"))
    assert f"{clean - 1} of 165 scenes (the other {165 - clean + 1} not run)" in table
    changed = sync.synced_verification(verification)
    assert "| 1, 3, 3 | 18 | 17 |" in changed and "| 1, 3, 3 | 18 | 18 |" in verification
    assert changed.count("`0:1,0:3,0:3`") == verification.count("`0:1,0:3,0:3`") - 1
