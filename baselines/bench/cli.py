"""``ost-bench``: run a sweep of scenes x controllers x seeds, and report on it.

    ost-bench run [--out DIR] [--suite standard|smoke]         # the standard suite by default
    ost-bench run --out DIR --controllers hcp,hcp-no-deadlock-handling,my.ost,run/model.zip \\
        --robots 2,3 --objects 3,6 --n-max 2 --seeds 0-99 [--area 10,12x8] [--latency 1,5] \\
        [--timeouts auto,300:12] [--priority index,object-size] [--max-cycles 10000]
    ost-bench run ... [--workers K] [--backend processes|ray|serial] [--address HOST:PORT]
    ost-bench report DIR

A killed ``run`` resumes where it stopped when started again with the same arguments.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import Any

from baselines.backends import BACKENDS, run_all
from baselines.bench import grid as g
from baselines.bench.progress import Progress
from baselines.bench.store import Store
from baselines.bench.suites import SUITES, Block, order_tasks, suite
from baselines.controllers import parse_controllers
from baselines.records import make_record, versions
from baselines.runner import Task

GRID_OPTIONS = (
    "controllers",
    "robots",
    "objects",
    "n_max",
    "seeds",
    "area",
    "latency",
    "timeouts",
    "priority",
    "max_cycles",
)


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(
        prog="ost-bench", description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    sub = top.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a sweep (resumes a stopped one)")
    run.add_argument("--out", default="bench-out", help="sweep folder (default bench-out)")
    run.add_argument("--suite", choices=sorted(SUITES), help="a named suite (default standard)")
    run.add_argument(
        "--controllers",
        help="comma-separated: hcp, hcp-no-deadlock-handling, "
        "hcp-literal, random, greedy, FILE.ost, CHECKPOINT.zip (default hcp)",
    )
    run.add_argument("--robots", help="N values (default 4)")
    run.add_argument("--objects", help="M values (default 8)")
    run.add_argument("--n-max", help="n_max values (default 3)")
    run.add_argument("--seeds", help="seeds, e.g. 0-99 (default 0-9)")
    run.add_argument("--area", help="SIDE or WxH in metres, comma-separated (default 20)")
    run.add_argument("--latency", help="message latency in ticks (default 1)")
    run.add_argument("--timeouts", help="auto or WAIT:BLOCKED ticks (default auto)")
    run.add_argument("--priority", help="index, object-size, discovery-time (default index)")
    run.add_argument("--max-cycles", help="ticks before truncation (default 10000)")
    run.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="parallel episodes (default: the CPU count)",
    )
    run.add_argument("--backend", choices=BACKENDS, default="processes")
    run.add_argument("--address", help="Ray cluster address (default: start a local one)")
    run.add_argument(
        "--retry-errors", action="store_true", help="recompute records whose episode failed"
    )
    report = sub.add_parser("report", help="write DIR/report.md and DIR/figures/")
    report.add_argument("dir")
    return top


def blocks_of(args: argparse.Namespace) -> tuple[list[Block], dict[str, Any]]:
    """The sweep's blocks and the manifest that describes them; ValueError on bad options."""
    given = [o for o in GRID_OPTIONS if getattr(args, o) is not None]
    if args.suite is not None and given:
        flags = ", ".join("--" + o.replace("_", "-") for o in given)
        raise ValueError(f"--suite cannot be combined with grid options ({flags})")
    if not given:
        name = args.suite or "standard"
        return suite(name), {"suite": name}
    grid = g.Grid(
        robots=g.int_list(args.robots or "4", "--robots", low=1),
        objects=g.int_list(args.objects or "8", "--objects"),
        n_max=g.int_list(args.n_max or "3", "--n-max", low=1),
        areas=g.areas(args.area or "20"),
        latency=g.int_list(args.latency or "1", "--latency", low=1),
        timeouts=g.timeouts(args.timeouts or "auto"),
        priority=g.priorities(args.priority or "index"),
        max_cycles=g.int_list(args.max_cycles or "10000", "--max-cycles", low=1)[0],
    )
    seeds = tuple(g.int_list(args.seeds or "0-9", "--seeds"))
    controllers = tuple(parse_controllers(args.controllers or "hcp"))
    manifest = {"grid": {o: getattr(args, o) for o in GRID_OPTIONS}}
    return [Block(tuple(grid.scenes()), controllers, seeds)], manifest


def run(args: argparse.Namespace) -> int:
    blocks, manifest = blocks_of(args)
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    if args.address is not None and args.backend != "ray":
        raise ValueError("--address needs --backend ray")
    store = Store(args.out)
    tasks = order_tasks(blocks)
    removed = store.clean()
    plan = store.plan(tasks, retry_errors=args.retry_errors)
    for line in plan.corrupt:
        print(f"recomputing {line}", file=sys.stderr)
    store.write_manifest(
        {**manifest, "episodes": len(tasks), "versions": versions(), "argv": sys.argv[1:]}
    )
    print(
        f"ost-bench: {len(tasks)} episodes, {plan.kept} already stored, {len(plan.todo)} to run"
        f" ({args.backend}, {args.workers} workers) -> {store.records}"
        + (f"; removed {removed} partial writes" if removed else ""),
        file=sys.stderr,
    )
    progress = Progress(len(plan.todo))

    def keep(task: Task, outcome: dict[str, Any]) -> None:
        record = make_record(task, outcome)
        store.write(record)
        progress.update(error=record["status"] == "error")

    run_all(plan.todo, keep, workers=args.workers, backend=args.backend, address=args.address)
    progress.close()
    errors = [r for r in store.all() if r["status"] == "error"]
    print(f"ost-bench: done; {len(errors)} episodes ended in an error", file=sys.stderr)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    top = parser()
    args = top.parse_args(argv)
    try:
        if args.command == "run":
            return run(args)
        from baselines.bench.report import write_report

        written = write_report(args.dir)
        for p in written:
            print(f"wrote {p}")
        return 0
    except ValueError as exc:
        top.error(str(exc))
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
