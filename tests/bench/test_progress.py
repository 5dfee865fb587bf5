"""The progress bar: count, percentage and an ETA from the rate so far."""

from __future__ import annotations

import io

from baselines.bench.progress import Progress, clock


def test_clock():
    assert clock(0) == "0:00:00" and clock(3725.9) == "1:02:05"


def test_log_lines_carry_count_and_eta(monkeypatch):
    now = [100.0]
    monkeypatch.setattr("baselines.bench.progress.time.monotonic", lambda: now[0])
    stream = io.StringIO()
    p = Progress(4, stream=stream, every=0.0)
    now[0] = 110.0
    p.update()  # one episode in 10 s: three left, 30 s
    now[0] = 120.0
    p.update(error=True)
    lines = stream.getvalue().splitlines()
    assert "1/4  25.0% elapsed 0:00:10 ETA 0:00:30" in lines[0]
    assert "2/4  50.0% elapsed 0:00:20 ETA 0:00:20 errors 1" in lines[1]
    assert lines[1].count("#") == 15
