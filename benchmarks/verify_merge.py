"""Gather the scenes of several ``verify --results`` files into one:
``python -m benchmarks.verify_merge INTO FROM [FROM ...]``.

INTO takes each scene of the FROM files (results files of the same setting: script digest,
robots, timing, reductions) that it lacks, or holds unfinished where a FROM file has it
finished; its scenes are then written in name order, atomically, under its lock. A scene that
two files hold finished with other states or findings, or a file of another setting, is refused
and nothing is written (exit status 2). Prints the scenes added.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from protocols.verify.results import merge


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.verify_merge", description=__doc__)
    parser.add_argument("into", type=Path, help="the results file that takes the scenes")
    parser.add_argument("sources", type=Path, nargs="+", help="results files to take them from")
    args = parser.parse_args(argv)
    try:
        added = merge(args.into, list(args.sources))
    except (OSError, ValueError) as exc:
        print(exc, file=sys.stderr)
        return 2
    for name in added:
        print(f"added: {name}")
    print(f"{len(added)} scenes added to {args.into}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
