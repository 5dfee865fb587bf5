"""``python -m protocols show|check|verify SCRIPT``: render, check or verify a script (shipped
name or path)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from protocols.errors import ScriptError
from protocols.graph import graph_of
from protocols.loader import load, shipped_names
from protocols.render import RENDERERS


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m protocols", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    show = sub.add_parser("show", help="render a protocol set or one of its module sets")
    show.add_argument("script", help=f"a shipped script ({', '.join(shipped_names())}) or a path")
    show.add_argument("--module", help="render only the module set of this functional module")
    show.add_argument("--protocol", help="which protocol set (default: the script's default)")
    show.add_argument("--format", choices=sorted(RENDERERS), default="table")
    check = sub.add_parser("check", help="parse and validate; exit 1 with the errors on stderr")
    check.add_argument("script", help=f"a shipped script ({', '.join(shipped_names())}) or a path")
    verify = sub.add_parser(
        "verify", help="explore every state of small scenes and check the protocol's properties"
    )
    verify.add_argument("script", help=f"a shipped script ({', '.join(shipped_names())}) or a path")
    verify.add_argument("--robots", type=int, default=2, help="N (1..4, default 2)")
    verify.add_argument(
        "--objects", type=int, help="M (1..4, default 2, or the --scene's number of objects)"
    )
    verify.add_argument(
        "--n-max", type=int, help="largest n_i (1..N, default 2, or the --scene's largest n)"
    )
    verify.add_argument(
        "--scene",
        action="append",
        help="explore this scene only: per object subarea:n, comma-separated (e.g. 0:2,1:2); "
        "again for more scenes, each with the same number of objects (--jobs explores them "
        "at once)",
    )
    verify.add_argument(
        "--approach-failures",
        action="store_true",
        help="let any robot's approach to its job's object fail (C-approach-failed: an owner's "
        "or a helper's) at any moment",
    )
    verify.add_argument("--trace-dir", help="write each counterexample here as JSON Lines")
    verify.add_argument(
        "--gif",
        help="play each counterexample in the env (its scene and message order) and write a "
        "GIF here",
    )
    verify.add_argument(
        "--max-states",
        type=int,
        default=5_000_000,
        help="leave a scene unfinished (verdict INCOMPLETE, with the depth to which it was "
        "explored whole) beyond this many states and go on with the next (default 5,000,000: "
        "under 1 GB)",
    )
    verify.add_argument(
        "--checkpoints",
        metavar="DIR",
        help="save each scene being explored in DIR (a file per scene, written atomically) "
        "about every --checkpoint-minutes, so that a run stopped mid-scene and started again "
        "with the same DIR explores on from where it was saved; removed once the scene is done",
    )
    verify.add_argument(
        "--checkpoint-minutes",
        type=float,
        default=15.0,
        help="with --checkpoints: minutes between two saves of a scene (default 15)",
    )
    verify.add_argument(
        "--progress",
        action="store_true",
        help="print on stderr how many scenes there are to explore, each scene's states and "
        "verdict when done, and, while a scene is explored, its states so far about once a "
        "minute",
    )
    verify.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="explore this many scenes at once, in worker processes (default 1; memory grows "
        "with it)",
    )
    verify.add_argument(
        "--results",
        help="keep each scene's result in this file as it is done (JSON Lines, rewritten "
        "atomically); a rerun with the same file takes the scenes it holds from it and explores "
        "the rest (same script, robots and variant, else an error); runs may share it",
    )
    verify.add_argument(
        "--stored-only",
        action="store_true",
        help="with --results: explore nothing; report the scenes the file holds and name how "
        "many of the size it lacks (verdict PARTIAL, exit status 1, when it lacks some)",
    )
    verify.add_argument(
        "--timed",
        action="store_true",
        help="the timed variant: integer clocks, and no blocked broadcast unless every robot "
        "is stuck (WAITING or BLOCKED, or standing at a job it joined)",
    )
    verify.add_argument("--latency", type=int, help="with --timed: message latency (ticks, 1)")
    verify.add_argument("--wait-timeout", type=int, help="with --timed: ticks in WAITING (6)")
    verify.add_argument("--blocked-timeout", type=int, help="with --timed: ticks in BLOCKED (3)")
    verify.add_argument("--travel", type=int, help="with --timed: longest journey (ticks, 2)")
    verify.add_argument(
        "--any-timing",
        action="store_true",
        default=None,
        help="with --timed: every timing of the env at this latency at once: a timeout may "
        "expire at any tick from 2 x latency + 1 on, a journey end at any tick (not with "
        "--wait-timeout, --blocked-timeout, --travel)",
    )
    verify.add_argument(
        "--calm",
        help="with --timed: the states every robot must be in at a blocked broadcast, unless "
        "it stands at a job it joined whose group is incomplete (comma-separated; "
        "WAITING,BLOCKED)",
    )
    args = parser.parse_args(argv)
    if args.command == "verify":
        from protocols.verify.run import main as verify_main

        return verify_main(args)
    try:
        script = load(args.script)
    except ScriptError as exc:
        print(exc, file=sys.stderr)
        return 1
    if args.command == "check":
        for ps in script.protocol_sets.values():
            print(
                f"{script.name}: protocol set {ps.name}: ok ({len(ps.module_sets)} module sets "
                f"{', '.join(ps.modules)}; {len(ps.rules)} rules after expansion; "
                f"{len(ps.states)} states)"
            )
        return 0
    protocol = script.default
    if args.protocol is not None:
        if args.protocol not in script.protocol_sets:
            print(
                f"unknown protocol set {args.protocol!r}; {script.name} has "
                f"{', '.join(script.protocol_sets)}",
                file=sys.stderr,
            )
            return 2
        protocol = script.protocol_sets[args.protocol]
    if args.module is not None and args.module not in protocol.modules:
        print(
            f"unknown module {args.module!r}; {protocol.name} has {', '.join(protocol.modules)}",
            file=sys.stderr,
        )
        return 2
    sys.stdout.write(RENDERERS[args.format](graph_of(protocol, args.module)))
    return 0
