"""What the commander and the navigator tell the ground station, queued in the order it happened
until the MAVLink module takes it."""
from __future__ import annotations

from typing import Any

Event = tuple[str, Any]  # (kind, value): the value's type depends on the kind


class Events:
    """("statustext", (MAV_SEVERITY, text)), ("reached", seq), ("current", seq), ("mode", Mode),
    ("armed", bool)."""

    def __init__(self) -> None:
        self._queue: list[Event] = []

    def emit(self, kind: str, value: object) -> None:
        self._queue.append((kind, value))

    def say(self, text: str, severity: int) -> None:
        self.emit("statustext", (severity, text))

    def drain(self) -> list[Event]:
        """Everything since the last drain."""
        out, self._queue = self._queue, []
        return out
