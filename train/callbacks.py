"""What a training run reports while it runs: a progress bar, the OST's episode figures in
TensorBoard, and resumable checkpoints.

Each is an SB3 callback. Checkpoints are taken at the start of a rollout (after the previous
update), so that a resumed run collects the same next rollout an uninterrupted one would.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import IO, Any

from stable_baselines3.common.callbacks import BaseCallback

from ost_env.env import EPISODE_KEY
from train.checkpoints import save_checkpoint


def _clock(seconds: float) -> str:
    seconds = max(0, round(seconds))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class ProgressBar(BaseCallback):
    """``[#######-------]  43 %  17,408/40,000 steps  612 steps/s  ETA 0:00:36`` on stderr, at
    most every ``every`` seconds (redrawn in place on a terminal, a new line every 20 times as
    long elsewhere), and a last line when training stops. Timesteps are SB3's (one per slot per
    env step; SB3 finishes the rollout it is in, so a run may end past its total)."""

    def __init__(
        self, total: int, stream: IO[str] | None = None, every: float = 0.5, width: int = 24
    ) -> None:
        super().__init__()
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.every = every
        self.width = width
        self._start = 0.0
        self._first = 0
        self._shown = 0.0

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()
        self._first = self.model.num_timesteps
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def line(self, done: int, elapsed: float) -> str:
        total = max(self.total, done)
        fraction = done / total if total else 1.0
        filled = round(fraction * self.width)
        rate = (done - self._first) / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else float("nan")
        eta_text = _clock(eta) if eta == eta else "?"
        return (
            f"[{'#' * filled}{'-' * (self.width - filled)}] {fraction:4.0%}  "
            f"{done:,}/{total:,} steps  {rate:,.0f} steps/s  ETA {eta_text}"
        )

    def _show(self, last: bool = False) -> None:
        text = self.line(self.model.num_timesteps, time.perf_counter() - self._start)
        if self._tty:
            self.stream.write("\r" + text + ("\n" if last else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def _on_step(self) -> bool:
        now = time.perf_counter()
        if now - self._shown >= (self.every if self._tty else 20 * self.every):
            self._shown = now
            self._show()
        return True

    def _on_training_end(self) -> None:
        self._show(last=True)


class EpisodeFigures(BaseCallback):
    """Logs each finished episode's record (from the infos' ``"ost_episode"``) and the rate of
    decisions: ``ost/completed``, ``ost/completion_ticks`` (completed episodes only),
    ``ost/delivered``, ``ost/deadlocks_entered``, ``ost/deadlocks_unresolved``, ``ost/stalls``,
    ``ost/decisions_per_second`` (slots with a decision pending, per second of training)."""

    KEYS = ("completed", "delivered", "deadlocks_entered", "deadlocks_unresolved", "stalls")

    def __init__(self) -> None:
        super().__init__()
        self._start = 0.0
        self.decisions = 0
        self.episodes = 0

    def _on_training_start(self) -> None:
        self._start = time.perf_counter()

    def _on_step(self) -> bool:
        infos: list[dict[str, Any]] = self.locals.get("infos", [])
        # a slot answered a decision when its info says one was pending
        self.decisions += sum(1 for info in infos if info.get("decision", -1) >= 0)
        seen: set[int] = set()
        for info in infos:
            record = info.get(EPISODE_KEY)
            if record is None or id(record) in seen:
                continue
            seen.add(id(record))
            self.episodes += 1
            for key in self.KEYS:
                self.logger.record_mean(f"ost/{key}", float(record[key]))
            if record["completed"]:
                self.logger.record_mean("ost/completion_ticks", float(record["ticks"]))
        elapsed = time.perf_counter() - self._start
        if elapsed > 0:
            self.logger.record("ost/decisions_per_second", self.decisions / elapsed)
        return True


class Checkpoints(BaseCallback):
    """A resumable checkpoint (:func:`train.checkpoints.save_checkpoint`) at the first rollout
    start after every ``every`` timesteps, and at the end of training."""

    def __init__(self, folder: str | Path, every: int) -> None:
        super().__init__()
        self.folder = Path(folder)
        self.every = every
        self._last = 0
        self.saved: list[Path] = []

    def _on_training_start(self) -> None:
        self._last = self.model.num_timesteps

    def _on_rollout_start(self) -> None:
        if self.model.num_timesteps - self._last >= self.every:
            self._save()

    def _on_step(self) -> bool:
        return True

    def save_now(self) -> None:
        """A checkpoint of the state training stopped in (called after ``learn`` returns)."""
        self._save()

    def _save(self) -> None:
        self._last = self.model.num_timesteps
        env = self.model.get_env()
        assert env is not None  # a model that trains has its env
        self.saved.append(save_checkpoint(self.model, env, self.folder))
