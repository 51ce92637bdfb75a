"""The navigator's mode protocol, as PX4's ``NavigatorMode`` (src/modules/navigator/navigator_mode.h):
the navigator calls ``on_activation`` when the commander switches to the mode (or the vehicle arms
in it, or the mode restarts), ``on_active`` every step while it is the active mode, and
``on_inactive`` when it is left (or the vehicle disarms).

What a mode flies is a job: a generator (``job``) started at activation and advanced once then
and once per step, that plans legs of the reference plan from the current reference and waits
for them to be flown. A mode never switches modes: when it is done and another mode should
take over (Takeoff -> Hold, a mission's NAV_RETURN_TO_LAUNCH -> Return) it sets ``handover``,
and the commander decides.
"""
from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING

from autopilot.commander.modes import Mode

if TYPE_CHECKING:
    from autopilot.navigator.navigator import Navigator


class NavigatorMode:
    """One mode of ``nav``; subclasses define ``job``."""

    def __init__(self, nav: Navigator):
        self.nav = nav
        self.handover: Mode | None = None  # done: the mode to switch to (the commander's decision)
        self._job: Iterator[None] | None = None

    def on_activation(self) -> None:
        """Start the job and plan its first leg at once."""
        self.handover = None
        self._job = self.job()
        self._advance()

    def on_active(self) -> None:
        self._advance()

    def on_inactive(self) -> None:
        self._job = None

    def _advance(self) -> None:
        if self._job is None:
            return
        try:
            next(self._job)
        except StopIteration:
            self._job = None

    def job(self) -> Iterator[None]:
        """What the mode flies from its activation on (nav.t is the time of each step)."""
        raise NotImplementedError
