"""The README's table of ``protocols verify`` results: each shipped script (and the test
fixtures' known-bad variants) on each scene size, with states explored, time and verdict.

``python -m benchmarks.verify_table [--max-states K] [--only SCRIPT]
[--mode untimed|timed|any-timing] [--jobs J]`` runs every case (or those of one script, one
mode) and prints the Markdown table; a case with scenes past the state limit (per scene) is
reported INCOMPLETE with how many, and the verdict of the others. ``--jobs``: scenes explored
at once, as ``verify --jobs``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from protocols import load
from protocols.verify.run import verify

FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "verify" / "fixtures"

UNTIMED, TIMED, ANY = "untimed", "timed", "any-timing"
MODES = (UNTIMED, TIMED, ANY)
TIMING: dict[str, dict[str, bool] | None] = {UNTIMED: None, TIMED: {}, ANY: {"any_timing": True}}
SHOWN = {UNTIMED: "", TIMED: "timed", ANY: "any timing"}  # the table's mode column

CASES: list[tuple[str, str, str, int, int, int]] = [
    # (script, what it is, mode, robots, objects, n_max)
    ("hcp", "", UNTIMED, 1, 1, 1),
    ("hcp", "", UNTIMED, 1, 2, 1),
    ("hcp", "", UNTIMED, 1, 3, 1),
    ("hcp", "", UNTIMED, 1, 4, 1),
    ("hcp", "", UNTIMED, 2, 1, 2),
    ("hcp", "", UNTIMED, 2, 2, 2),
    ("hcp", "", UNTIMED, 3, 1, 2),
    ("hcp", "", UNTIMED, 3, 1, 3),
    ("hcp", "", UNTIMED, 2, 3, 2),
    ("hcp", "", UNTIMED, 3, 2, 2),
    ("hcp-literal", "", UNTIMED, 2, 2, 2),
    ("hcp-no-deadlock-handling", "", UNTIMED, 2, 2, 2),
    (str(FIXTURES / "hcp-no-late-reject.ost"), "hcp without X10", UNTIMED, 3, 1, 2),
    ("hcp", "", TIMED, 1, 1, 1),
    ("hcp", "", TIMED, 1, 2, 1),
    ("hcp", "", TIMED, 1, 3, 1),
    ("hcp", "", TIMED, 2, 1, 2),
    ("hcp", "", TIMED, 2, 2, 2),
    ("hcp", "", TIMED, 3, 1, 3),
    ("hcp", "", TIMED, 3, 2, 3),
    ("hcp", "", TIMED, 2, 3, 2),
    ("hcp", "", TIMED, 3, 3, 3),
    ("hcp", "", TIMED, 1, 4, 1),
    ("hcp", "", TIMED, 2, 4, 2),
    ("hcp", "", TIMED, 4, 1, 4),
    ("hcp", "", TIMED, 4, 2, 2),
    (str(FIXTURES / "hcp-early-blocked.ost"), "H13 broadcasts blocked at once", TIMED, 2, 2, 2),
    (
        str(FIXTURES / "hcp-wait-from-entry.ost"),
        "hcp's H12 as printed, without X17",
        TIMED,
        2,
        2,
        2,
    ),
    ("hcp-literal", "", TIMED, 2, 2, 2),
    ("hcp", "", ANY, 1, 1, 1),
    ("hcp", "", ANY, 1, 2, 1),
    ("hcp", "", ANY, 1, 3, 1),
    ("hcp", "", ANY, 1, 4, 1),
    ("hcp", "", ANY, 2, 1, 2),
    ("hcp", "", ANY, 2, 2, 2),
    ("hcp", "", ANY, 3, 1, 3),
    ("hcp", "", ANY, 2, 3, 2),
    ("hcp", "", ANY, 3, 2, 2),
    ("hcp", "", ANY, 3, 2, 3),
    ("hcp", "", ANY, 2, 4, 2),
    ("hcp", "", ANY, 4, 1, 4),
    (str(FIXTURES / "hcp-early-blocked.ost"), "H13 broadcasts blocked at once", ANY, 2, 2, 2),
    (str(FIXTURES / "hcp-wait-from-entry.ost"), "hcp's H12 as printed, without X17", ANY, 2, 2, 2),
    ("hcp-literal", "", ANY, 2, 2, 2),
]


def _name(script: str, what: str) -> str:
    if "/" not in script:
        return f"`{script}`"
    shown = Path(script).relative_to(FIXTURES.parents[2])
    return f"`{shown}` ({what})" if what else f"`{shown}`"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.verify_table", description=__doc__)
    parser.add_argument("--max-states", type=int, default=8_000_000)
    parser.add_argument(
        "--only",
        default=None,
        help="run the cases of this script only (a shipped name or a fixture's file stem)",
    )
    parser.add_argument("--mode", choices=MODES, default=None)
    parser.add_argument(
        "--jobs", type=int, default=1, help="scenes explored at once (worker processes)"
    )
    args = parser.parse_args(argv)
    print("| script | mode | N | M | n_max | states | cpu | wall | verdict |")
    print("|---|---|---|---|---|---|---|---|---|")
    for script, what, mode, n, m, k in CASES:
        if args.only is not None and args.only not in (script, Path(script).stem):
            continue
        if args.mode is not None and args.mode != mode:
            continue
        v = verify(
            load(script),
            n,
            m,
            k,
            limit=args.max_states,
            timed=TIMING[mode],
            jobs=args.jobs,
        )
        verdict = ", ".join(f.prop for f in v.findings) if v.findings else "ok"
        if v.truncated:
            verdict = f"INCOMPLETE: {v.unfinished()}"
        print(
            f"| {_name(script, what)} | {SHOWN[mode]} | {n} | {m} | {k} | "
            f"{v.states:,} | {v.cpu_seconds:.1f} s | {v.seconds:.1f} s | {verdict} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
