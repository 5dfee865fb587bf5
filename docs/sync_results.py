"""Rewrite what the docs show of the verification results kept in ``docs/verify/results``:
``python docs/sync_results.py``, after adding scenes to a file there.

- README.md: each row of the verifier's results table whose wall says "runs with `--results`"
  (``benchmarks.verify_table.row`` of the kept files, exploring nothing), and the summary's
  count of the untimed N = 3, M = 3 scenes verified clean;
- docs/verification.md: its generated blocks of untimed N = 3 (``benchmarks.verify_scenes``):
  the scenes of M = 2 and of M = 3 by the n of their objects, and each scene held of the
  groups with two or more objects of n >= 2.

``tests/test_sync_results.py`` fails when the docs and the kept files disagree.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # benchmarks, run as a script
sys.path.insert(0, str(Path(__file__).resolve().parent))  # generated_blocks, beside this file

from generated_blocks import replaced

from benchmarks import verify_scenes, verify_table
from ost_env.atomic import write_text

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
VERIFICATION = ROOT / "docs" / "verification.md"
KEPT = ROOT / "docs" / "verify" / "results"
UNTIMED_N3 = KEPT / "hcp-untimed-N3.jsonl"
STORED = "| runs with `--results` |"
SUMMARY = "| untimed | N = 1, M <= 4;"  # the summary's untimed row


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def readme_row(line: str) -> str:
    """A results-table row of scenes run apart, made again from the kept files."""
    name, shown, n, m, k = _cells(line)[:5]
    size = (int(n), int(m), int(k))
    for script, what, mode, *case in verify_table.CASES:
        shown_as = (verify_table.shown_name(script, what), verify_table.SHOWN[mode])
        if shown_as == (name, shown) and tuple(case) == size:
            return verify_table.row(script, what, mode, *size, results=KEPT, stored_only=True)
    raise ValueError(f"README.md: no case of verify_table has the row {line[:80]!r}")


def each_groups(path: Path, objects: int, n_max: int) -> list[tuple[int, ...]]:
    """The groups (sorted n of the objects) with two or more objects of n >= 2 of which the
    file holds a scene, in order."""
    _, done, _, robots = verify_scenes.opened(path)
    out = []
    for needs, members in sorted(verify_scenes.groups_of(robots, objects, n_max).items()):
        if sum(1 for n in needs if n >= 2) >= 2 and any(str(s) in done for s in members):
            out.append(needs)
    return out


def blocks() -> dict[str, str]:
    """docs/verification.md's generated blocks: each a table, a blank line and its closing
    line."""
    out = {}
    for m in (2, 3):
        out[f"untimed-n3-m{m}-groups"] = "\n".join(verify_scenes.table(UNTIMED_N3, m, 3)) + "\n"
        groups = each_groups(UNTIMED_N3, m, 3)
        out[f"untimed-n3-m{m}-each"] = "\n".join(verify_scenes.each(UNTIMED_N3, m, 3, groups))
        out[f"untimed-n3-m{m}-each"] += "\n"
    return out


def summary(line: str) -> str:
    """The summary's untimed row with its count of N = 3, M = 3 scenes verified clean (by
    group) and of those left."""
    made = verify_scenes.table(UNTIMED_N3, 3, 3)
    groups = [_cells(x) for x in made[2 : made.index("") - 1]]  # the "all" row left out
    clean = sum(int(g[2]) for g in groups)
    whole = sum(int(g[1]) for g in groups)
    said = "; ".join(
        f"{'all ' + total if done == total else f'{done} of {total}'} of n {needs}"
        for needs, total, done, *_ in groups
        if done != "0"
    )
    cells = _cells(line)
    cells[2] = f"N = 3, M = 3, n <= 3: {clean} of {whole}, by the n of their objects: {said}"
    cells[3] = re.sub(r"^the other \d+ ", f"the other {whole - clean} ", cells[3])
    return "| " + " | ".join(cells) + " |"


def synced_readme(text: str) -> str:
    lines = text.split("\n")
    if not any(x.startswith(SUMMARY) for x in lines):
        raise ValueError(f"README.md has no summary row starting {SUMMARY!r}")
    for i, line in enumerate(lines):
        if STORED in line:
            lines[i] = readme_row(line)
        elif line.startswith(SUMMARY):
            lines[i] = summary(line)
    return "\n".join(lines)


def synced_verification(text: str) -> str:
    return replaced(text, blocks(), "docs/verification.md")


def main() -> int:
    for path, sync in ((README, synced_readme), (VERIFICATION, synced_verification)):
        text = path.read_text(encoding="utf-8")
        new = sync(text)
        if new != text:
            write_text(path, new)
            print(f"{path.relative_to(ROOT)} updated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
