"""The simulator's truth log (``DIR/sim_truth.bin`` of ``coax-sitl --log-dir``), written as the
flight goes, and its one reader.

File: the 8 bytes ``MAGIC``, then records, each a one-byte tag and a little-endian payload:

- ``R`` (a row per sensor period), 32 float64: t (s), state (18) = the plant's [q (8), qd (8),
  w1, w2] at the start of the period, applied (4) = [tau_p, tau_r, w1, w2] as the rigid body
  receives them, command (4) = the held command, armed (1.0 / 0.0), wind (3) = the air's
  velocity of the period (m/s, W z up; zeros in still air), airspeed (1) = the body CoM's speed
  through the air (m/s; ``SimulatorCore.airspeed``);
- ``E`` (an event: a crash, a fault), float64 t (s), uint16 n, then n bytes of UTF-8 text.

Records go out whole through ``coax_cli.logfile`` (flushed every wall second; an event at
once), so a killed simulator leaves every row up to about a second before, and a failed write
(disk full) stops the log with one warning, keeping what was written. The reader returns what
the file holds up to a cut last record and says whether it was cut.
"""
from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from coax_cli.logfile import LogFile, WriteErrorHandler

if TYPE_CHECKING:
    from sitl.core import SimulatorCore

TRUTH_FILE = "sim_truth.bin"  # its name in a log folder
MAGIC = b"COAXTRU\x02"  # format version 2 (version 1: rows without wind and airspeed, 28 wide)
_ROW_TAG, _EVENT_TAG = ord("R"), ord("E")
_WIDTH = 32  # float64 per row
_ROW = np.dtype([("tag", "u1"), ("v", "<f8", (_WIDTH,))])  # packed: 1 + 256 bytes
_EVENT = struct.Struct("<dH")


class TruthLog(LogFile):
    """Streams one row per sensor period (``record``) and the events (``event``) into ``path``
    (the module doc has the layout). ``on_write_error``: told once when a write fails."""

    def __init__(self, path: str | os.PathLike, flush_interval_s: float = 1.0,
                 on_write_error: WriteErrorHandler | None = None):
        super().__init__(path, flush_interval_s, on_write_error)
        self._sink.append(MAGIC)
        self.flush()  # a valid, empty log from the start
        self._row = np.empty(_WIDTH)

    def record(self, core: SimulatorCore) -> None:
        """The row of the core's current period (before ``advance``)."""
        r = self._row
        r[0] = core.t
        r[1:19] = core.plant.state
        r[19:23] = core.applied_inputs()
        r[23:27] = core.command
        r[27] = core.armed
        r[28:31] = core.wind_w
        r[31] = core.airspeed
        self._sink.append(b"R" + r.tobytes())

    def event(self, t: float, text: str) -> None:
        """An event at sim time t (s), e.g. "crash at t = ..., impact ... m/s (rotor)"; written
        to the file at once. Text beyond 65535 bytes of UTF-8 is cut."""
        data = text.encode()[:0xFFFF]
        self._check_open()
        self._sink.append(b"E" + _EVENT.pack(t, len(data)) + data)
        self.flush()


@dataclass(frozen=True)
class LoggedTruth:
    """A truth log read back: n rows, the events, and whether the file ended in a cut record."""
    t: np.ndarray  # (n,) s
    state: np.ndarray  # (n, 18) plant [q, qd, w1, w2]
    applied: np.ndarray  # (n, 4) [tau_p, tau_r, w1, w2] as the rigid body receives them
    command: np.ndarray  # (n, 4) the held command
    armed: np.ndarray  # (n,) bool
    wind: np.ndarray  # (n, 3) the air's velocity, m/s in W (z up)
    airspeed: np.ndarray  # (n,) m/s
    events: list[tuple[float, str]]  # (t s, text)
    complete: bool  # False: the file ends in a cut record (a killed process, a failed write)


def read_truth(path: str | os.PathLike) -> LoggedTruth:
    """Read a truth log written by :class:`TruthLog`; a cut last record is left out (``complete``
    False). ValueError if the file is not a truth log."""
    buf = Path(path).read_bytes()
    if not buf.startswith(MAGIC):
        raise ValueError(f"{path}: not a coax-sitl truth log")
    tags = np.frombuffer(buf, np.uint8)
    blocks: list[np.ndarray] = []
    events: list[tuple[float, str]] = []
    p, end = len(MAGIC), len(buf)
    while p < end:
        if buf[p] == _ROW_TAG:
            whole = (end - p) // _ROW.itemsize
            run = np.flatnonzero(tags[p:p + whole * _ROW.itemsize:_ROW.itemsize] != _ROW_TAG)
            k = int(run[0]) if len(run) else whole  # consecutive rows from p
            if k == 0:
                break
            blocks.append(np.frombuffer(buf, _ROW, k, p)["v"])
            p += k * _ROW.itemsize
        elif buf[p] == _EVENT_TAG and p + 1 + _EVENT.size <= end:
            t, n = _EVENT.unpack_from(buf, p + 1)
            text_at = p + 1 + _EVENT.size
            if text_at + n > end:
                break
            events.append((t, buf[text_at:text_at + n].decode(errors="replace")))
            p = text_at + n
        else:
            break
    rows = np.concatenate(blocks) if blocks else np.zeros((0, _WIDTH))
    return LoggedTruth(t=rows[:, 0], state=rows[:, 1:19], applied=rows[:, 19:23], command=rows[:, 23:27],
                       armed=rows[:, 27] != 0.0, wind=rows[:, 28:31], airspeed=rows[:, 31], events=events,
                       complete=p == end)
