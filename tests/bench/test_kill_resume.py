"""A real sweep process killed mid-run and restarted: no missing, duplicate or partial record,
and every record equal to an uninterrupted run's."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from baselines.bench.cli import main
from baselines.records import check_record

ROOT = Path(__file__).resolve().parents[2]
ARGS = [
    "--controllers",
    "hcp,hcp-no-deadlock-handling",
    "--robots",
    "2",
    "--objects",
    "2",
    "--n-max",
    "2",
    "--area",
    "8",
    "--max-cycles",
    "300",
    "--seeds",
    "0-7",
]


def sweep(out: Path, *more: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "baselines.bench", "run", "--out", str(out), *ARGS, *more],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group: the kill takes its workers too
    )


def stored(out: Path) -> dict[str, dict]:
    return {
        str(p.relative_to(out)): json.loads(p.read_text())
        for p in (out / "records").rglob("*.json")
    }


def test_killed_sweep_resumes_without_loss(tmp_path):
    killed = tmp_path / "killed"
    proc = sweep(killed, "--workers", "2")
    deadline = time.monotonic() + 240
    while len(list((killed / "records").rglob("*.json"))) < 3:
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
        assert time.monotonic() < deadline, "the sweep wrote no records"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    proc.stderr.close()
    partial = stored(killed)
    assert 3 <= len(partial) < 16, "the kill came too late to test anything"
    for name, record in partial.items():
        scene, controller, seed = Path(name).parts[1:]
        assert check_record(record, (scene, controller, int(seed[:-5]))) is None

    resumed = sweep(killed, "--workers", "2")
    _, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err.decode()
    assert f"{len(partial)} already stored, {16 - len(partial)} to run" in err.decode()
    assert not list((killed / "records").rglob("*.tmp"))

    whole = tmp_path / "whole"
    assert main(["run", "--out", str(whole), *ARGS, "--backend", "serial"]) == 0
    assert stored(killed) == stored(whole)
    assert len(stored(whole)) == 16
