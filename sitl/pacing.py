"""The simulator link's pacing policy (docs/protocol.md, "Lockstep"), without sockets or clocks.

``Pacer`` is told what happens on one connection: ``begin`` (connected), ``sent`` (a step's
messages went out), ``reply`` (a HIL_ACTUATOR_CONTROLS with its time_usec), each with the wall
time ``now`` (s, monotonic); ``next(now)`` answers what to do for the step in flight, and
``sleep_s`` how long to sleep after a step. The rules:

- Lockstep from the connection's first step: a step advances only once a reply with time_usec
  >= the step's has arrived. So a flight does not depend on how fast the autopilot answers its
  first step (split flights are repeatable).
- Start-up grace: if the connection's first step gets no reply within ``reply_timeout`` s, the
  autopilot is not in lockstep yet (PX4 may need sensor time before its first output) and the
  simulator free-runs: a step advances with the current (zero, disarmed) command when its slot
  ends, the slots paced at speed_factor x wall time (1 x when speed_factor is 0) from the end
  of the grace, after the socket was read at least once (also when behind the pace). A first
  reply that came during the free-run for an earlier step makes the step in flight wait for
  its own; lockstep from then on.
- Gone: ``reply_timeout`` s of wall time in lockstep without a reply newer than any before
  (replies to earlier steps, e.g. an autopilot catching up on a free-run backlog, count).
- Pace: in lockstep, speed_factor S > 0 keeps sim time at most S x wall time since ``begin``
  (or the start of the free-run) (``sleep_s``); 0 never sleeps.

Sim times are time_usec (the steps' clock), wall times seconds.
"""
from __future__ import annotations

import math
from enum import Enum


class Action(Enum):
    WAIT = "wait"  # read the socket (up to the seconds ``next`` returns), then ask again
    LOCKSTEP = "lockstep"  # the step's reply is in: advance
    FREE = "free"  # free-run: advance with the current command
    GONE = "gone"  # no reply within reply_timeout in lockstep: the autopilot is gone


class Pacer:
    """When the simulator advances, on one connection at a time (see the module doc).
    ``period_us``: the step's length in sim time."""

    def __init__(self, speed_factor: float, reply_timeout: float, period_us: int):
        if speed_factor < 0 or not math.isfinite(speed_factor):
            raise ValueError(f"speed factor must be >= 0 (got {speed_factor})")
        if not (reply_timeout > 0 and math.isfinite(reply_timeout)):
            raise ValueError(f"reply timeout must be positive (got {reply_timeout})")
        self.speed_factor = float(speed_factor)
        self.reply_timeout = float(reply_timeout)
        self.period_us = int(period_us)
        self._free_pace = self.speed_factor if self.speed_factor > 0 else 1.0
        self.begin(0.0, 0)

    def begin(self, now: float, time_usec: int) -> None:
        """A new connection at wall time now, sim time time_usec: its first step waits for its
        reply (up to reply_timeout, then free-run until the first reply)."""
        self._wall0, self._sim0 = now, time_usec
        self.lockstep = False  # a reply has arrived on this connection
        self.free_run = False  # the start-up grace ran out without a reply
        self.reply_usec = -1  # the newest reply's time_usec
        self._step_usec = 0
        self._awaiting = False  # the step in flight waits for its reply (the grace or gone timer runs)
        self._deadline = math.inf
        self._polled = False

    def reply(self, time_usec: int, now: float) -> None:
        """A HIL_ACTUATOR_CONTROLS stamped time_usec arrived at now (also one that is rejected)."""
        self.lockstep = True
        if time_usec > self.reply_usec:
            self.reply_usec = time_usec
            if self._awaiting:  # the autopilot is there: the gone timer starts again
                self._deadline = now + self.reply_timeout

    def sent(self, time_usec: int, now: float) -> None:
        """The step of time_usec went out at now."""
        self._step_usec = time_usec
        self._awaiting = self.lockstep or not self.free_run
        self._polled = False
        if self._awaiting:
            self._deadline = now + self.reply_timeout
        else:  # the end of the step's free-run slot
            self._deadline = self._wall0 + (time_usec + self.period_us - self._sim0) / 1e6 / self._free_pace

    def next(self, now: float) -> tuple[Action, float]:
        """What to do for the step in flight at now, and for WAIT the seconds to read for."""
        if self.reply_usec >= self._step_usec:
            return Action.LOCKSTEP, 0.0
        remaining = self._deadline - now
        if remaining > 0.0 or not self._polled:
            self._polled = True
            return Action.WAIT, max(remaining, 0.0)
        if self._awaiting:
            if self.lockstep:
                return Action.GONE, 0.0
            # the start-up grace ran out: free-run, the slots paced from now on
            self.free_run, self._awaiting = True, False
            self._wall0, self._sim0 = now, self._step_usec + self.period_us
            return Action.FREE, 0.0
        if not self.lockstep:
            return Action.FREE, 0.0
        self._awaiting = True  # the first reply came during this step's free-run: wait for ours
        self._deadline = now + self.reply_timeout
        return Action.WAIT, self.reply_timeout

    def sleep_s(self, time_usec: int, now: float) -> float:
        """Wall seconds to sleep at now after advancing to time_usec (0: none)."""
        if self.speed_factor > 0.0 and self.lockstep:
            return max(0.0, self._wall0 + (time_usec - self._sim0) / 1e6 / self.speed_factor - now)
        return 0.0
