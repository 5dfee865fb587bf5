"""The README's table of ``protocols verify`` results: each shipped script (and the test
fixtures' known-bad variants) on each scene size, with states explored, time and verdict.

``python -m benchmarks.verify_table [--max-states K] [--only SCRIPT]
[--mode untimed|timed|any-timing] [--size N,M,K ...] [--jobs J] [--progress] [--results DIR]
[--stored-only]``
runs every case (or those of one script, one mode, the given sizes) and prints the Markdown
table; a case with scenes past the state limit (per scene) is reported INCOMPLETE with how
many, and the verdict of the others. ``--jobs``: scenes explored at once, as ``verify --jobs``
(the wall cell says so);
``--progress``: each scene's line on stderr as it is done, as ``verify --progress``;
``--results DIR``: each case keeps its scenes' results in DIR (one file per script, mode and
N, as ``verify --results``), so a rerun of a stopped table explores only what is missing (a
row's cpu then counts the stored scenes' time too; its wall is this run's). ``--stored-only``
(with ``--results``): explore nothing and make each row of the scenes DIR holds, saying how many
of the size's scenes it lacks; the wall cell then says the row ``runs with `--results```, as
the row's scenes were run apart.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from protocols import load
from protocols.verify.run import to_stderr, verify

FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "verify" / "fixtures"

UNTIMED, TIMED, ANY = "untimed", "timed", "any-timing"
MODES = (UNTIMED, TIMED, ANY)
TIMING: dict[str, dict[str, bool] | None] = {UNTIMED: None, TIMED: {}, ANY: {"any_timing": True}}
SHOWN = {UNTIMED: "", TIMED: "timed", ANY: "any timing"}  # the table's mode column

HCP_SIZES = {  # (robots, objects, n_max) of the hcp rows, per mode
    UNTIMED: [(1, 1, 1), (1, 2, 1), (1, 3, 1), (1, 4, 1), (2, 1, 2), (2, 2, 2), (3, 1, 2),
              (3, 1, 3), (2, 3, 2), (2, 4, 2), (3, 2, 2), (3, 2, 3), (3, 3, 3)],
    TIMED: [(1, 1, 1), (1, 2, 1), (1, 3, 1), (2, 1, 2), (2, 2, 2), (3, 1, 3), (3, 2, 3),
            (2, 3, 2), (3, 3, 3), (1, 4, 1), (2, 4, 2), (4, 1, 4), (4, 2, 2)],
    ANY: [(1, 1, 1), (1, 2, 1), (1, 3, 1), (1, 4, 1), (2, 1, 2), (2, 2, 2), (3, 1, 3),
          (2, 3, 2), (3, 2, 2), (3, 2, 3), (3, 3, 2), (3, 3, 3), (2, 4, 2), (4, 1, 4)],
}  # fmt: skip
EARLY = (str(FIXTURES / "hcp-early-blocked.ost"), "H13 broadcasts blocked at once", 2, 2, 2)
FROM_ENTRY = (
    str(FIXTURES / "hcp-wait-from-entry.ost"),
    "hcp's H12 as printed, without X17",
    2,
    2,
    2,
)
KNOWN_BAD: dict[str, list[tuple[str, str, int, int, int]]] = {  # (script, what it is, size)
    UNTIMED: [
        ("hcp-literal", "", 2, 2, 2),
        ("hcp-no-deadlock-handling", "", 2, 2, 2),
        (str(FIXTURES / "hcp-no-late-reject.ost"), "hcp without X10", 3, 1, 2),
    ],
    TIMED: [EARLY, FROM_ENTRY, ("hcp-literal", "", 2, 2, 2)],
    ANY: [EARLY, FROM_ENTRY, ("hcp-literal", "", 2, 2, 2)],
}


def _cases() -> list[tuple[str, str, str, int, int, int]]:
    """(script, what it is, mode, robots, objects, n_max) of every row, in the README's order."""
    out: list[tuple[str, str, str, int, int, int]] = []
    for mode in MODES:
        out += [("hcp", "", mode, n, m, k) for n, m, k in HCP_SIZES[mode]]
        out += [(script, what, mode, n, m, k) for script, what, n, m, k in KNOWN_BAD[mode]]
    return out


CASES = _cases()


def shown_name(script: str, what: str) -> str:
    if "/" not in script:
        return f"`{script}`"
    shown = Path(script).relative_to(FIXTURES.parents[2])
    return f"`{shown}` ({what})" if what else f"`{shown}`"


def _size(text: str) -> tuple[int, int, int]:
    parts = text.split(",")
    if len(parts) != 3 or not all(p.strip().isdigit() for p in parts):
        raise argparse.ArgumentTypeError(
            f"a size is N,M,K (robots, objects, n_max: three whole numbers), got {text!r}"
        )
    n, m, k = (int(p) for p in parts)
    return n, m, k


def row(
    script: str,
    what: str,
    mode: str,
    n: int,
    m: int,
    k: int,
    *,
    limit: int = 8_000_000,
    jobs: int = 1,
    progress: bool = False,
    results: Path | None = None,
    stored_only: bool = False,
) -> str:
    """The table's row of one case: verified now, or, with ``stored_only``, made of the scenes
    its file in the folder ``results`` holds (``not run`` if there is no such file)."""
    file = None if results is None else results / f"{Path(script).stem}-{mode}-N{n}.jsonl"
    if stored_only and (file is None or not file.is_file()):
        return f"| {shown_name(script, what)} | {SHOWN[mode]} | {n} | {m} | {k} | | | | not run |"
    v = verify(
        load(script),
        n,
        m,
        k,
        limit=limit,
        timed=TIMING[mode],
        jobs=jobs,
        progress=to_stderr if progress else None,
        results=file,
        stored_only=stored_only,
    )
    verdict = ", ".join(f.prop for f in v.findings) if v.findings else "ok"
    if v.truncated:
        verdict = f"INCOMPLETE: {v.unfinished()}"
    if v.not_run:
        whole, lacking = v.scenes + len(v.not_run), len(v.not_run)
        verdict = f"{v.scenes} of {whole} scenes (the other {lacking} not run): {verdict}"
    wall = "runs with `--results`" if stored_only else f"{v.seconds:,.1f} s"
    if jobs > 1 and not stored_only:
        wall += f" (`--jobs {jobs}`)"  # scenes explored at once: wall below cpu
    return (
        f"| {shown_name(script, what)} | {SHOWN[mode]} | {n} | {m} | {k} | "
        f"{v.states:,} | {v.cpu_seconds:,.1f} s | {wall} | {verdict} |"
    )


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
        "--size",
        type=_size,
        action="append",
        default=None,
        metavar="N,M,K",
        help="run the cases of this size only (robots, objects, n_max); repeatable",
    )
    parser.add_argument(
        "--jobs", type=int, default=1, help="scenes explored at once (worker processes)"
    )
    parser.add_argument(
        "--progress",
        action="store_true",
        help="print each scene's size and verdict to stderr as it is done (stdout: the table)",
    )
    parser.add_argument(
        "--results",
        type=Path,
        default=None,
        metavar="DIR",
        help="keep each case's scene results in DIR (one file per script, mode and N) and take "
        "the scenes already there from it",
    )
    parser.add_argument(
        "--stored-only",
        action="store_true",
        help="with --results: explore nothing; each row is of the scenes DIR holds and says how "
        "many of the size's scenes it lacks",
    )
    args = parser.parse_args(argv)
    if args.stored_only and args.results is None:
        parser.error("--stored-only makes the rows of the scenes a --results DIR holds: give one")
    print("| script | mode | N | M | n_max | states | cpu | wall | verdict |")
    print("|---|---|---|---|---|---|---|---|---|")
    for script, what, mode, n, m, k in CASES:
        if args.only is not None and args.only not in (script, Path(script).stem):
            continue
        if args.mode is not None and args.mode != mode:
            continue
        if args.size is not None and (n, m, k) not in args.size:
            continue
        print(
            row(
                script,
                what,
                mode,
                n,
                m,
                k,
                limit=args.max_states,
                jobs=args.jobs,
                progress=args.progress,
                results=args.results,
                stored_only=args.stored_only,
            ),
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
