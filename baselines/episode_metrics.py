"""Per-episode metrics (issue item 5), watched tick by tick beside the env's own record.

The env's record counts deadlocks the oracle confirmed; :class:`Monitor` adds what needs the
timeline: how long each confirmed deadlock lasted (from its verdict's first tick, as the oracle
counts, to the tick the verdict stopped holding), and the protocol's own declarations against
the oracle. A ``blocked`` broadcast (rule H16: a robot that timed out in BLOCKED declares a
deadlock) is a *false detection* when it is sent at a tick whose verdict does not hold; a
confirmed deadlock during whose verdict no ``blocked`` was broadcast is *undeclared*.
"""

from __future__ import annotations

from typing import Any

DEADLOCK_KINDS = ("isblocked", "notblocked", "blocked")
"""Messages that only deadlock handling sends (H13-H17): its message cost."""

STATUSES = ("completed", "deadlock", "truncated", "error")


class Monitor:
    """Call :meth:`tick` after every completed tick of ``env``."""

    def __init__(self, env: Any) -> None:
        self.env = env
        self.sent = env.channel.sent_by_kind
        self.blocked_seen = self.sent.get("blocked", 0)
        self.false_detections = 0
        self.declared_in_verdict = False  # some blocked broadcast during the current verdict
        self.verdict_start = 0
        self.was_verdict = False
        self.was_deadlocked = False
        self.resolution_ticks: list[int] = []
        self.declared = 0
        self.undeclared = 0

    def tick(self) -> None:
        oracle, now = self.env.oracle, self.env.tick
        blocked = self.sent.get("blocked", 0)
        new = blocked - self.blocked_seen
        self.blocked_seen = blocked
        verdict = bool(oracle.verdict)
        if verdict and not self.was_verdict:
            self.verdict_start = now
            self.declared_in_verdict = False
        if new:
            if verdict:
                self.declared_in_verdict = True
            else:
                self.false_detections += new
        if self.was_deadlocked and not oracle.deadlocked:
            self.resolution_ticks.append(now - self.verdict_start)
            self._count_declared()
        self.was_verdict = verdict
        self.was_deadlocked = bool(oracle.deadlocked)

    def _count_declared(self) -> None:
        if self.declared_in_verdict:
            self.declared += 1
        else:
            self.undeclared += 1

    def metrics(self, record: dict[str, Any], decisions: int) -> dict[str, Any]:
        """The episode's metrics from the env's final record and what was watched."""
        if self.was_deadlocked:  # unresolved at the end: declared or not, it still counts
            self._count_declared()
            self.was_deadlocked = False
        config = self.env.config
        dt, n = config.dt, config.n_robots
        states = record["time_in_state"]
        waiting, blocked = states.get("WAITING", 0), states.get("BLOCKED", 0)
        messages = dict(record["messages"])
        return {
            "completed": bool(record["completed"]),
            "ticks": int(record["ticks"]),
            "seconds": float(record["seconds"]),
            "completion_seconds": float(record["seconds"]) if record["completed"] else None,
            "delivered": int(record["delivered"]),
            "n_objects": int(record["n_objects"]),
            "n_robots": n,
            "deadlocks_entered": int(record["deadlocks_entered"]),
            "deadlocks_resolved": int(record["deadlocks_resolved"]),
            "deadlocks_unresolved": int(record["deadlocks_unresolved"]),
            "deadlocked_ticks": int(record["deadlocked_ticks"]),
            "deadlocks_transient": int(record["deadlocks_transient"]),
            "resolution_ticks": list(self.resolution_ticks),
            "blocked_broadcasts": int(messages.get("blocked", 0)),
            "false_detections": self.false_detections,
            "deadlocks_declared": self.declared,
            "deadlocks_undeclared": self.undeclared,
            "waiting_ticks": int(waiting),
            "blocked_ticks": int(blocked),
            "waiting_seconds_per_robot": (waiting + blocked) * dt / n,
            "messages": messages,
            "messages_total": int(record["messages_total"]),
            "deadlock_messages": sum(int(messages.get(k, 0)) for k in DEADLOCK_KINDS),
            "stalls": int(record["stalls"]),
            "stalled_ticks": int(record["stalled_ticks"]),
            "decisions": decisions,
            "time_in_state": dict(states),
            "script": record["script"],
        }


def status_of(metrics: dict[str, Any]) -> str:
    """completed; deadlock (not completed, a confirmed deadlock in force at the end); else
    truncated (the tick limit ran out for another reason: a stall, a livelock, slowness)."""
    if metrics["completed"]:
        return "completed"
    if metrics["deadlocks_unresolved"]:
        return "deadlock"
    return "truncated"
