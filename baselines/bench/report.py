"""``ost-bench report DIR``: DIR/report.md (claims, per-scene table) and DIR/figures/*.png.

Everything is computed from the valid records in DIR/records; files that fail their check are
listed in the report and left out of every number.
"""

from __future__ import annotations

import json
from pathlib import Path

from baselines.bench import figures
from baselines.bench.claims import check_all, claims_table
from baselines.bench.store import Store
from baselines.bench.tables import by, summarise, summary_table
from ost_env.atomic import write_text

FIGURES = (
    ("time_vs_robots", "Completion time vs N, and the speed-up against the smallest team"),
    ("time_vs_objects", "Completion time vs M"),
    ("waiting_vs_robots", "Waiting time vs N"),
    ("deadlock_rates", "Deadlock rate per scene and controller"),
    ("message_cost", "Message cost of deadlock handling"),
)


def write_report(root: str | Path) -> list[Path]:
    store = Store(root)
    if not store.records.is_dir():
        raise ValueError(f"{root}: no records/ folder; run `ost-bench run --out {root}` first")
    records = list(store.all())
    if not records:
        raise ValueError(f"{root}: no valid records")
    invalid = store.invalid()
    groups = by(records, "scene", "controller")
    order = {name: i for i, name in enumerate(_scene_order(records))}
    summaries = [
        summarise(rs)
        for _, rs in sorted(groups.items(), key=lambda kv: (order[kv[0][0]], kv[0][1]))
    ]
    claims = check_all(records)
    out = Path(root)
    written: list[Path] = []
    shown: list[tuple[str, str]] = []
    for name, title in FIGURES:
        path = out / "figures" / f"{name}.png"
        if name in ("deadlock_rates", "message_cost"):
            made = getattr(figures, name)(summaries, path)
        else:
            made = getattr(figures, name)(records, path)
        if made is not None:
            written.append(made)
            shown.append((name, title))
    statuses = {
        s: sum(r["status"] == s for r in records)
        for s in ("completed", "deadlock", "truncated", "error")
    }
    manifest = _manifest(out)
    lines = [
        "# ost-bench report",
        "",
        f"{len(records)} episodes ({', '.join(f'{v} {k}' for k, v in statuses.items())}) over "
        f"{len({r['scene'] for r in records})} scenes and "
        f"{len({r['controller'] for r in records})} controllers; ost-env "
        f"{records[0]['project_version']}" + (f", sweep: {manifest}" if manifest else "") + ".",
        "",
        "Completion times are interquartile means (IQM) over completed episodes with "
        "stratified-bootstrap 95 % CIs; rates are Wilson 95 % intervals, or the rule of three "
        "(< 3/n) when nothing happened. Deadlocks are the oracle's (protocol-independent); "
        "`blocked` broadcasts sent while the oracle's verdict did not hold are false detections, "
        "confirmed deadlocks during which none was sent are undeclared.",
        "",
        "## The paper's claims",
        "",
        claims_table(claims),
        "## Per scene and controller",
        "",
        summary_table(summaries),
        "## Figures",
        "",
    ]
    for name, title in shown:
        lines += [f"### {title}", "", f"![{title}](figures/{name}.png)", ""]
    if invalid:
        lines += ["## Records left out (failed their check)", ""]
        lines += [f"- {line}" for line in invalid] + [""]
    errors = [r for r in records if r["status"] == "error"]
    if errors:
        lines += ["## Episodes that failed", ""]
        lines += [
            f"- {r['scene']} / {r['controller']} / seed {r['seed']}: {r['error']}"
            for r in errors[:50]
        ] + [""]
    written.append(write_text(out / "report.md", "\n".join(lines)))
    return written


def _scene_order(records: list[dict[str, object]]) -> list[str]:
    """Scenes by family, then by their first appearance (the sweep's order)."""
    seen: dict[str, tuple[str, int, int]] = {}
    for i, r in enumerate(records):
        name = str(r["scene"])
        cfg = r["scene_config"]
        n = int(cfg.get("n_robots", 4)) if isinstance(cfg, dict) else 0
        m = int(cfg.get("n_objects", 8)) if isinstance(cfg, dict) else 0
        seen.setdefault(name, (str(r["family"]), n * 10_000 + m, i))
    return sorted(seen, key=lambda k: seen[k])


def _manifest(root: Path) -> str:
    try:
        data = json.loads((root / "sweep.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return ""
    if "suite" in data:
        return f"suite {data['suite']}"
    return "grid " + " ".join(f"--{k.replace('_', '-')} {v}" for k, v in data["grid"].items() if v)
