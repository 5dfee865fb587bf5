"""The README's table of ``protocols verify`` results: each shipped script (and the test
fixtures' known-bad variants) on each scene size, with states explored, time and verdict.

``python -m benchmarks.verify_table [--max-states K] [--only SCRIPT] [--mode timed|untimed]
[--jobs J]`` runs every case (or those of one script, one mode) and prints the Markdown table;
a case with scenes past the state limit (per scene) is reported INCOMPLETE with how many, and
the verdict of the others. ``--jobs``: scenes explored at once, as ``verify --jobs``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from protocols import load
from protocols.verify.run import verify

FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "verify" / "fixtures"

CASES: list[tuple[str, str, bool, int, int, int]] = [
    # (script, what it is, timed, robots, objects, n_max)
    ("hcp", "", False, 1, 1, 1),
    ("hcp", "", False, 1, 2, 1),
    ("hcp", "", False, 1, 3, 1),
    ("hcp", "", False, 1, 4, 1),
    ("hcp", "", False, 2, 1, 2),
    ("hcp", "", False, 2, 2, 2),
    ("hcp", "", False, 3, 1, 2),
    ("hcp", "", False, 3, 1, 3),
    ("hcp", "", False, 2, 3, 2),
    ("hcp", "", False, 3, 2, 2),
    ("hcp-literal", "", False, 2, 2, 2),
    ("hcp-no-deadlock-handling", "", False, 2, 2, 2),
    (str(FIXTURES / "hcp-no-late-reject.ost"), "hcp without X10", False, 3, 1, 2),
    ("hcp", "", True, 1, 1, 1),
    ("hcp", "", True, 1, 2, 1),
    ("hcp", "", True, 1, 3, 1),
    ("hcp", "", True, 2, 1, 2),
    ("hcp", "", True, 2, 2, 2),
    ("hcp", "", True, 3, 1, 3),
    ("hcp", "", True, 3, 2, 3),
    ("hcp", "", True, 2, 3, 2),
    ("hcp", "", True, 3, 3, 3),
    ("hcp", "", True, 1, 4, 1),
    ("hcp", "", True, 2, 4, 2),
    ("hcp", "", True, 4, 1, 4),
    ("hcp", "", True, 4, 2, 2),
    (str(FIXTURES / "hcp-early-blocked.ost"), "H13 broadcasts blocked at once", True, 2, 2, 2),
    (
        str(FIXTURES / "hcp-wait-from-entry.ost"),
        "hcp's H12 as printed, without X17",
        True,
        2,
        2,
        2,
    ),
    ("hcp-literal", "", True, 2, 2, 2),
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
    parser.add_argument("--mode", choices=("timed", "untimed"), default=None)
    parser.add_argument(
        "--jobs", type=int, default=1, help="scenes explored at once (worker processes)"
    )
    args = parser.parse_args(argv)
    print("| script | mode | N | M | n_max | states | cpu | wall | verdict |")
    print("|---|---|---|---|---|---|---|---|---|")
    for script, what, timed, n, m, k in CASES:
        if args.only is not None and args.only not in (script, Path(script).stem):
            continue
        if args.mode is not None and (args.mode == "timed") != timed:
            continue
        v = verify(
            load(script),
            n,
            m,
            k,
            limit=args.max_states,
            timed={} if timed else None,
            jobs=args.jobs,
        )
        verdict = ", ".join(f.prop for f in v.findings) if v.findings else "ok"
        if v.truncated:
            verdict = f"INCOMPLETE: {v.unfinished()}"
        print(
            f"| {_name(script, what)} | {'timed' if timed else ''} | {n} | {m} | {k} | "
            f"{v.states:,} | {v.cpu_seconds:.1f} s | {v.seconds:.1f} s | {verdict} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
