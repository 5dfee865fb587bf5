"""A progress bar with ETA on stderr, with no dependency.

On a terminal it redraws one line; otherwise (a log file under nohup) it writes a line at most
every ``every`` seconds, and at the end.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


def clock(seconds: float) -> str:
    s = int(max(0.0, seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


class Progress:
    def __init__(
        self, total: int, label: str = "", stream: TextIO | None = None, every: float = 30.0
    ) -> None:
        self.total, self.label = total, label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.every = every
        self.done = 0
        self.errors = 0
        self.started = time.monotonic()
        self.last = -float("inf")

    def line(self) -> str:
        elapsed = time.monotonic() - self.started
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        eta = clock(left) if rate > 0 else "?"
        width = 30
        filled = width * self.done // self.total if self.total else width
        bar = "#" * filled + "." * (width - filled)
        pct = 100.0 * self.done / self.total if self.total else 100.0
        errors = f" errors {self.errors}" if self.errors else ""
        return (
            f"{self.label}[{bar}] {self.done}/{self.total} {pct:5.1f}% "
            f"elapsed {clock(elapsed)} ETA {eta}{errors}"
        )

    def update(self, error: bool = False) -> None:
        self.done += 1
        self.errors += bool(error)
        now = time.monotonic()
        if self.tty:
            self.stream.write("\r" + self.line())
            self.stream.flush()
        elif now - self.last >= self.every or self.done == self.total:
            self.stream.write(self.line() + "\n")
            self.stream.flush()
            self.last = now

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
