"""The main job: one episode of the default scenario with a scripted protocol.

``python -m baselines.episode [--script hcp] [--seed 0] [--out out]`` plays one episode with every
module scripted, prints the episode record, and writes into ``--out``: ``episode.gif`` (the
episode), ``episode.json`` (the record, and under ``"replay"`` what replays it: seed, full
config, script files with their sha256, package versions; ``baselines.replay.replay`` plays it
again), ``SCRIPT-rules.md`` (the rule table and Mermaid state diagram) and ``SCRIPT.dot``
(Graphviz). Every file is written atomically. Exit status 0 if the episode completed, else 1.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

from baselines.replay import replay_info
from ost_env import ost_v0
from ost_env.atomic import write_text
from ost_env.gif import record_episode
from protocols.errors import ScriptError
from protocols.graph import graph_of
from protocols.loader import load
from protocols.protocol_set import Script
from protocols.render import dot, mermaid, table


def write_rule_diagram(script: Script, name: str, out: Path) -> list[Path]:
    """The rule table + Mermaid diagram (Markdown) and the DOT diagram of a loaded script,
    named ``name`` (its shipped name or file stem)."""
    graph = graph_of(script.default)
    markdown = f"{table(graph)}\n```mermaid\n{mermaid(graph)}```\n"
    return [
        write_text(out / f"{name}-rules.md", markdown),
        write_text(out / f"{name}.dot", dot(graph)),
    ]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m baselines.episode", description=__doc__)
    parser.add_argument("--script", default="hcp", help="shipped script name or .ost path")
    parser.add_argument("--seed", type=int, default=0, help="the episode's seed, an int >= 0")
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the files")
    parser.add_argument(
        "--every", type=int, default=10, help="keep every k-th frame in the GIF (an int >= 1)"
    )
    parser.add_argument("--no-gif", action="store_true", help="skip the GIF (faster)")
    args = parser.parse_args(argv)
    if args.seed < 0:
        parser.error(f"argument --seed: must be an int >= 0, got {args.seed}")
    if args.every < 1:
        parser.error(f"argument --every: must be an int >= 1, got {args.every}")
    try:
        script = load(args.script)
    except ScriptError as exc:
        parser.error(f"argument --script: {exc}")
    out: Path = args.out
    written = write_rule_diagram(script, Path(args.script).stem, out)
    if args.no_gif:
        env = ost_v0.parallel_env(script=args.script)
        env.reset(seed=args.seed)
        while env.agents:
            env.step({a: 0 for a in env.agents})
        record = env.episode_record()
    else:
        gif = out / "episode.gif"
        env = ost_v0.parallel_env(script=args.script, render_mode="rgb_array")
        record = record_episode(env, gif, seed=args.seed, every=args.every)
        env.close()
        written.append(gif)
    saved = record | {"replay": replay_info(env)}
    written.append(write_text(out / "episode.json", json.dumps(saved, indent=2) + "\n"))
    print(json.dumps(record, indent=2))
    for path in written:
        print(f"wrote {path}")
    return 0 if record["completed"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
