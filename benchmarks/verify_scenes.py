"""The scenes of one size that a ``verify --results`` file holds, grouped by the n of their
objects: how many scenes of each group the size has, how many of them the file holds explored
whole with every property holding, the least and most states of those, and their states and
cpu in all, as a Markdown table (docs/verification.md's table of untimed N = 3, M = 3), then a
line naming the file's script, robots and mode (untimed, timed or any timing: the table does
not hold it) and the scenes it holds that are unfinished or failing (``none``).

``python -m benchmarks.verify_scenes FILE --objects M --n-max K``: the file names its script
and robots; a file written for another version of the script (its digest) is refused. With
``--each 2,2`` (again for more groups) it lists instead each scene of those groups the file
holds, in ``verify --scene`` form: its states, the depth it was explored to, whether it
finished, its findings and its cpu.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from protocols import load
from protocols.verify.explore import scenes
from protocols.verify.results import Stored, read, script_digest
from protocols.verify.world import Scene


def opened(path: Path) -> tuple[dict[str, Any], dict[str, Stored], str, int]:
    """The file's header and scenes, its script's name and its robots; refused if written for
    another version of the script."""
    head, done = read(path)
    name, robots = str(head["script"]), int(head["robots"])
    if script_digest(load(name)) != head["script_sha256"]:
        raise ValueError(
            f"{path} was written for another version of {name} (digest "
            f"{str(head['script_sha256'])[:8]}): its scenes say nothing of {name} as it is now"
        )
    return head, done, name, robots


def groups_of(robots: int, objects: int, n_max: int) -> dict[tuple[int, ...], list[Scene]]:
    """The scenes of the size by the sorted n of their objects, each in scene order."""
    groups: dict[tuple[int, ...], list[Scene]] = {}
    for scene in scenes(robots, objects, n_max):
        groups.setdefault(tuple(sorted(scene.needs)), []).append(scene)
    return groups


def each(path: Path, objects: int, n_max: int, needs: list[tuple[int, ...]]) -> list[str]:
    """A table of each scene of the groups ``needs`` (sorted n of the objects) that the file
    holds, then a line naming the setting and how many of the groups' scenes it lacks."""
    head, done, name, robots = opened(path)
    groups = groups_of(robots, objects, n_max)
    wrong = [g for g in needs if g not in groups]
    if wrong:
        raise ValueError(
            f"no scene of {objects} objects of n <= {n_max} has objects of n {wrong[0]}; "
            f"the groups are {', '.join(','.join(map(str, g)) for g in sorted(groups))}"
        )
    out = [
        "| scene | states | explored to depth | finished | findings | cpu |",
        "|---|---|---|---|---|---|",
    ]
    lacking = 0
    for group in needs:
        for scene in groups[group]:
            r = done.get(str(scene))
            if r is None:
                lacking += 1
                continue
            where = ",".join(f"{h}:{n}" for h, n in zip(scene.homes, scene.needs, strict=True))
            found = ", ".join(f.prop for _, f, _, _ in r.found) or "none"
            finished = "no" if r.truncated else "yes"
            cells = [
                f"`{where}`",
                f"{r.states:,}",
                str(r.depth),
                finished,
                found,
                f"{r.cpu:,.1f} s",
            ]
            out.append("| " + " | ".join(cells) + " |")
    out.append("")
    out.append(f"Of these groups ({name}, N = {robots}, {mode(head)}), not held: {lacking}.")
    return out


def table(path: Path, objects: int, n_max: int) -> list[str]:
    """The table's lines and the closing line, for the scenes of ``objects`` objects of n up to
    ``n_max`` (and the file's robots)."""
    head, done, name, robots = opened(path)
    groups = {k: [str(s) for s in v] for k, v in groups_of(robots, objects, n_max).items()}
    out = [
        "| n of the objects | scenes | verified clean | states each | states in all | cpu in all |",
        "|---|---|---|---|---|---|",
    ]
    not_clean: list[str] = []
    every_clean: list[Stored] = []
    for needs in sorted(groups):
        held = [done[s] for s in groups[needs] if s in done]
        not_clean += [r.scene for r in held if r.truncated or r.found]
        clean = [r for r in held if not r.truncated and not r.found]
        every_clean += clean
        states = [r.states for r in clean]
        cells = [", ".join(map(str, needs)), str(len(groups[needs])), str(len(clean))]
        if clean:
            cpu = sum(r.cpu for r in clean)
            cells += [f"{min(states):,} to {max(states):,}", f"{sum(states):,}", f"{cpu:,.1f} s"]
        else:
            cells += ["", "", ""]
        out.append("| " + " | ".join(cells) + " |")
    whole = sum(len(v) for v in groups.values())
    states_all = sum(r.states for r in every_clean)
    cpu_all = sum(r.cpu for r in every_clean)
    out.append(f"| all | {whole} | {len(every_clean)} | | {states_all:,} | {cpu_all:,.1f} s |")
    out.append("")
    setting = f"{name}, N = {robots}, {mode(head)}"
    out.append(
        f"Held ({setting}), unfinished or failing: " + ("; ".join(not_clean) or "none") + "."
    )
    return out


def mode(head: dict[str, Any]) -> str:
    """The variant a results file's header was written by: untimed, timed or any timing."""
    timed = head["timed"]  # None, or the timed variant's settings
    if timed is None:
        return "untimed"
    return "any timing" if timed.get("any_timing") else "timed"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.verify_scenes", description=__doc__)
    parser.add_argument("file", type=Path, help="a results file of verify --results")
    parser.add_argument("--objects", type=int, required=True, help="M: objects per scene")
    parser.add_argument("--n-max", type=int, required=True, help="K: robots an object needs, most")
    parser.add_argument(
        "--each",
        action="append",
        metavar="N1,N2,...",
        help="list each scene held whose objects' n, sorted, are these (again for more groups)",
    )
    args = parser.parse_args(argv)
    try:
        if args.each:
            needs = [_needs(text) for text in args.each]
            lines = each(args.file, args.objects, args.n_max, needs)
        else:
            lines = table(args.file, args.objects, args.n_max)
    except (OSError, ValueError) as exc:
        print(exc, file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0


def _needs(text: str) -> tuple[int, ...]:
    try:
        return tuple(sorted(int(x) for x in text.split(",")))
    except ValueError:
        raise ValueError(
            f"--each {text!r}: give the objects' n, comma-separated (e.g. 2,3)"
        ) from None


if __name__ == "__main__":
    sys.exit(main())
