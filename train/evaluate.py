"""``python -m train.evaluate RUN_OR_CHECKPOINT [--seeds 0-99] [--out DIR] [--workers K]
[--baseline RUN ...]``

Plays a trained policy, the script (``hcp``, every module scripted) and a random policy for the
same module (the same robots, the same K options), and each ``--baseline`` run of the same
module, robots and env config (one trained with ``--total-timesteps 0`` is the untrained
policy), on the same seeds and the run's own env config, through the evaluation runner that
``ost-bench`` uses (:func:`baselines.runner.evaluate`). Writes into ``--out`` (default: the run
folder's ``eval/``): ``records.json`` (one record per episode), ``evaluation.md`` (a table:
success rate, completion time as the interquartile mean with a stratified-bootstrap 95 % CI,
deadlocks entered and unresolved, messages, decisions), ``completion.png`` (completion times per
controller) and ``learning_curve.png`` (the run's episode return and completion ticks over its
timesteps, from ``tb/progress.csv``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from baselines.bench.stats import Rate, bootstrap, iqm
from baselines.checkpoint import checkpoint_info, run_folder
from baselines.controllers import (
    CheckpointController,
    Controller,
    RandomController,
    ScriptController,
)
from baselines.runner import CONTROLLER_KEYS, Scene, Task, episode_config, evaluate
from ost_env.atomic import write_text, write_with


def parse_seeds(text: str) -> list[int]:
    """``0-99`` or ``1,5,9`` (ranges inclusive) -> seeds."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            lo, sep, hi = part.partition("-")
            seeds += list(range(int(lo), int(hi) + 1)) if sep else [int(lo)]
    except ValueError:
        raise ValueError(f"seeds must look like 0-99 or 1,5,9; got {text!r}") from None
    if not seeds or min(seeds) < 0 or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct ints >= 0, got {text!r}")
    return seeds


def find_model(path: Path) -> Path:
    """The ``model.zip`` of a run folder, of a resumable checkpoint folder
    (``RUN/checkpoints/ckpt-N``), or the file itself."""
    model = path / "model.zip" if path.is_dir() else path
    if not model.is_file():
        raise ValueError(f"{path}: no model.zip (train it with python -m train first)")
    return model


def trained_config(model: Path) -> dict[str, Any]:
    """The env config in the ``run.json`` of the run ``model`` belongs to."""
    run = json.loads((run_folder(model) / "run.json").read_text(encoding="utf-8"))
    return dict(run["env_config"])


def controllers_for(model: Path) -> list[Controller]:
    """The checkpoint, the script and a random policy for the same module, robots and K."""
    info = checkpoint_info(model)
    robots = tuple(sorted({r for _, rs in info.learned for r in rs}))
    n = int(trained_config(model)["n_robots"])
    return [
        CheckpointController(str(model)),
        ScriptController(info.script),
        RandomController(
            module=info.module,
            script=info.script,
            decision_options=info.decision_options,
            robots=None if robots == tuple(range(n)) else robots,
        ),
    ]


def baseline_for(model: Path, other: Path) -> CheckpointController:
    """``other``'s checkpoint, refused unless it learned the same module for the same robots
    with the same K on the same env config as ``model``."""
    found = find_model(other)
    mine, theirs = checkpoint_info(model), checkpoint_info(found)
    same = (mine.module, mine.learned, mine.decision_options, mine.script) == (
        theirs.module,
        theirs.learned,
        theirs.decision_options,
        theirs.script,
    )
    if not same:
        raise ValueError(
            f"--baseline {other}: it learned {theirs.module} for {theirs.learned} "
            f"(K={theirs.decision_options}, {theirs.script}), the run {mine.module} for "
            f"{mine.learned} (K={mine.decision_options}, {mine.script}); a baseline must be "
            "a run of the same module and robots"
        )
    if scene_for(found).config != scene_for(model).config:
        raise ValueError(
            f"--baseline {other}: its env config differs from the run's; a baseline must be "
            "trained with the same --config"
        )
    return CheckpointController(str(found))


def baseline_label(controller: CheckpointController) -> str:
    """``baseline NAME (T timesteps)``: T from the run's ``train.json``, or for a resumable
    checkpoint from its folder's name (``NAME`` then says which checkpoint of which run)."""
    model = Path(controller.path)
    run = run_folder(model)
    if run != model.parent:
        steps = int(model.parent.name.removeprefix("ckpt-"))
        return f"baseline {run.name} {model.parent.name} ({steps:,} timesteps)"
    summary = run / "train.json"
    if not summary.is_file():
        return f"baseline {run.name}"
    timesteps = json.loads(summary.read_text(encoding="utf-8"))["timesteps"]
    return f"baseline {run.name} ({timesteps:,} timesteps)"


def scene_for(model: Path) -> Scene:
    """The env config the run trained on, without the controller's settings."""
    scene = {k: v for k, v in trained_config(model).items() if k not in CONTROLLER_KEYS}
    scene.pop("render_mode", None)
    scene.pop("record_in_infos", None)
    return Scene("run", scene)


def summarise(records: Sequence[dict[str, Any]], labels: dict[str, str]) -> list[dict[str, Any]]:
    """One row per controller, in ``labels`` order."""
    rows = []
    for name, label in labels.items():
        mine = [r for r in records if r["controller"] == name]
        errors = [r for r in mine if r["status"] == "error"]
        if errors:
            raise RuntimeError(f"{label}: {len(errors)} episodes failed: {errors[0]['error']}")
        metrics = [r["metrics"] for r in mine]
        done = [m for m in metrics if m["completed"]]
        ticks = [float(m["ticks"]) for m in done]
        rows.append(
            {
                "controller": label,
                "name": name,
                "episodes": len(metrics),
                "completed": Rate(len(done), len(metrics)),
                "ticks": bootstrap([ticks]) if ticks else None,
                "ticks_values": ticks,
                "deadlocks_entered": sum(m["deadlocks_entered"] for m in metrics),
                "deadlocks_unresolved": sum(m["deadlocks_unresolved"] for m in metrics),
                "messages": iqm([float(m["messages_total"]) for m in metrics]),
                "decisions": iqm([float(m["decisions"]) for m in metrics]),
            }
        )
    return rows


def table(rows: Sequence[dict[str, Any]], seeds: Sequence[int], scene: Scene) -> str:
    lines = [
        f"Evaluation on {len(seeds)} seeds ({seeds[0]}..{seeds[-1]}), the run's env config: "
        + ", ".join(f"{k}={v}" for k, v in sorted(scene.config.items()) if v is not None),
        "",
        "| controller | completed | completion ticks, IQM [95 % CI] | deadlocks entered "
        "| unresolved | messages (IQM) | decisions (IQM) |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        ticks = row["ticks"].text(0) if row["ticks"] is not None else "n/a"
        lines.append(
            f"| {row['controller']} | {row['completed'].text()} | {ticks} | "
            f"{row['deadlocks_entered']} | {row['deadlocks_unresolved']} | "
            f"{row['messages']:.1f} | {row['decisions']:.1f} |"
        )
    lines.append("")
    lines.append(
        "Completion ticks over completed episodes only; CI: stratified bootstrap (2,000 "
        "resamples); rates: Wilson interval, rule of three at zero."
    )
    return "\n".join(lines) + "\n"


def _save_figure(figure: Any, path: Path) -> None:
    write_with(path, lambda handle: figure.savefig(handle, format="png", dpi=110))


def plot_completion(rows: Sequence[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(6, 3.2))
    for k, row in enumerate(rows):
        values = row["ticks_values"]
        axes.scatter([k] * len(values), values, s=8, alpha=0.35)
        if row["ticks"] is not None:
            e = row["ticks"]
            axes.errorbar(
                [k], [e.value], yerr=[[e.value - e.low], [e.high - e.value]], fmt="o", color="k"
            )
    axes.set_xticks(range(len(rows)), [r["controller"] for r in rows])
    axes.set_ylabel("completion ticks (completed episodes)")
    axes.set_title("IQM with 95 % CI over the evaluation seeds")
    figure.tight_layout()
    _save_figure(figure, path)
    plt.close(figure)


def plot_learning_curve(run: Path, path: Path) -> bool:
    """The run's learning curve from ``tb/progress.csv``; False when the run logged none."""
    log = run / "tb" / "progress.csv"
    if not log.is_file():
        return False
    with log.open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))

    def series(key: str) -> tuple[list[float], list[float]]:
        xs, ys = [], []
        for row in rows:
            x, y = row.get("time/total_timesteps", ""), row.get(key, "")
            if x and y and not math.isnan(float(y)):
                xs.append(float(x))
                ys.append(float(y))
        return xs, ys

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (left, right) = plt.subplots(1, 2, figsize=(8, 3))
    for axes, key, label in (
        (left, "rollout/ep_rew_mean", "episode return (team)"),
        (right, "ost/completion_ticks", "completion ticks (completed episodes)"),
    ):
        xs, ys = series(key)
        axes.plot(xs, ys, marker=".")
        axes.set_xlabel("timesteps")
        axes.set_title(label, fontsize=9)
    figure.tight_layout()
    _save_figure(figure, path)
    plt.close(figure)
    return True


def write_gifs(
    controllers: Sequence[Controller], scene: Scene, seed: int, out: Path
) -> dict[Path, dict[str, Any]]:
    """One episode of ``seed`` for the learned policy and the script (the first two of
    :func:`controllers_for`) as GIFs ``learned-SEED.gif`` and ``script-SEED.gif``, to be shown
    side by side; each GIF's episode record."""
    from ost_env import ost_v0
    from ost_env.gif import record_episode

    written = {}
    for label, controller in zip(("learned", "script"), controllers[:2], strict=True):
        config = episode_config(Task(scene, controller, seed))
        config["render_mode"] = "rgb_array"
        env = ost_v0.parallel_env(**config)
        path = out / f"{label}-{seed}.gif"
        record = record_episode(env, path, seed=seed, width=420, policy=controller.policy(seed))
        env.close()
        written[path] = record
    return written


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m train.evaluate", description=__doc__)
    parser.add_argument(
        "run",
        type=Path,
        help="a python -m train run folder, one of its checkpoints/ckpt-N folders, or a model.zip",
    )
    parser.add_argument("--seeds", default="0-99", help="episode seeds, e.g. 0-99 or 1,5,9")
    parser.add_argument("--out", type=Path, default=None, help="default: RUN/eval")
    parser.add_argument("--workers", type=int, default=1, help="worker processes")
    parser.add_argument(
        "--baseline",
        type=Path,
        action="append",
        default=[],
        help="another run (or model.zip) of the same module, robots and --config, played as a "
        "row of its own; repeatable. One trained with --total-timesteps 0 is the untrained "
        "policy",
    )
    parser.add_argument(
        "--gif",
        type=int,
        default=None,
        metavar="SEED",
        help="also write learned-SEED.gif and script-SEED.gif: one episode of each, side by side",
    )
    args = parser.parse_args(argv)
    try:
        if args.gif is not None and args.gif < 0:
            raise ValueError(f"--gif takes a seed >= 0, got {args.gif}")
        seeds = parse_seeds(args.seeds)
        model = find_model(args.run)
        controllers = controllers_for(model)
        baselines = [baseline_for(model, other) for other in args.baseline]
        names = [c.name for c in [*controllers, *baselines]]
        if len(set(names)) != len(names):
            raise ValueError(
                f"--baseline: two checkpoints share a name ({', '.join(names)}); the name is "
                "the run folder's, so give each run its own folder name"
            )
        scene = scene_for(model)
    except ValueError as exc:
        parser.error(str(exc))
    run = run_folder(model)
    default = "eval" if run == model.parent else f"eval-{model.parent.name}"  # a checkpoint's
    out = args.out if args.out is not None else run / default
    backend = "processes" if args.workers > 1 else "serial"
    records = evaluate(
        [*controllers, *baselines], [scene], seeds, workers=args.workers, backend=backend
    )
    roles = ("learned", "script", "random")
    labels = {c.name: label for c, label in zip(controllers, roles, strict=True)}
    labels.update({c.name: baseline_label(c) for c in baselines})
    rows = summarise(records, labels)
    text = table(rows, seeds, scene)
    write_text(out / "records.json", json.dumps(records, indent=1, sort_keys=True) + "\n")
    write_text(out / "evaluation.md", text)
    plot_completion(rows, out / "completion.png")
    curve = plot_learning_curve(run, out / "learning_curve.png")
    gifs = {} if args.gif is None else write_gifs(controllers, scene, args.gif, out)
    print(text, end="")
    print(
        f"written: {out}/evaluation.md, records.json, completion.png"
        + (", learning_curve.png" if curve else "")
        + "".join(f", {g.name}" for g in gifs)
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
