"""Telemetry log (.tlog) writer: the MAVLink stream as QGroundControl records it.

Each record is a big-endian uint64 timestamp in µs followed by the raw MAVLink packet as it
went on the wire (pymavlink's `mavutil.mavlink_connection(path)` reads it back, with the
time in `msg._timestamp`, seconds). QGC stamps UNIX time; pymavlink only needs the stamps to
be consistent. Flushing: by wall clock, at least every `flush_interval_s` seconds; a failed
write stops the log (warned once, `on_write_error`; coax_cli/logfile.py).
"""
from __future__ import annotations

import struct

from coax_cli.logfile import LogFile

_STAMP = struct.Struct(">Q")


class TlogWriter(LogFile):
    """Streaming .tlog writer."""

    def write(self, packet: bytes, t_us: int) -> None:
        """Record one MAVLink packet (bytes as sent or received) at time `t_us` (µs)."""
        self._check_open()
        self._sink.append(_STAMP.pack(t_us) + packet)
